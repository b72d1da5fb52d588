"""The thermal FMU's model adapter (thesis ch. 4): its FMI variables and lifecycle, once for FMI 2.0
and FMI 3.0 (front ends ``fmi2_slave``, ``fmi3_slave``; no FMI library here).

Two ways to feed ``ThermalModel``. Internal-cycle mode (``internal_cycle = true``, exact): every step is
``ThermalModel.simulate`` along the pendulum cycle of the ``cycle_*`` parameters, with the nut friction
torque the curve of the inputs ``nut_friction_curve.torque[k]`` at the constant outputs
``nut_friction_curve.speed[k]`` (start: the rig's measured Stribeck table). External-input mode: the
inputs ``spindle_speed``, ``nut_position``, ``nut_friction_torque`` are held over each step
(``ThermalModel.step``). A non-finite input, a step <= 0 or of more than :data:`MAX_INCREMENTS_PER_STEP`
increments, or before initialisation is Discard with a message; a parameter that cannot build the
model fails ``ExitInitializationMode``.
"""
from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
from ballscrew_rig import PendulumCycle
from ballscrew_rig.friction_curve import FRICTION_CURVE_VARIABLE, FrictionCurve
from ballscrew_rig.rig import load_rig_cached as load_rig
from ballscrew_rig.units import RPM_TO_RAD_S
from ballscrew_rig.vocabulary import COUPLING_COMPONENTS as COMPONENTS
from ballscrew_rig.vocabulary import SENSOR_NAMES
from ballscrew_slave.adapter import FmuModelAdapter, Logger
from ballscrew_slave.spec import VariableSpec
from ballscrew_slave.variables import (
    AMBIENT_TEMPERATURE,
    INITIAL_TEMPERATURE,
    INTERNAL_CYCLE,
    THERMAL_CYCLE_OUTPUTS,
    THERMAL_CYCLE_PARAMETERS,
    THERMAL_INPUTS,
    THERMAL_PARAMETERS,
    THERMAL_SCALAR_OUTPUTS,
    TIME_INCREMENT,
)

_MODEL_POOL: dict[tuple, list] = {}
"""Built models of terminated instances, by (rig, parameters, increment, initial temperature).

Building the FE model (meshes, matrices, factorisation) takes seconds; a new instance with the
same parameters takes a pooled model and resets it to its initial state instead."""
_POOL_SIZE = 2
MAX_INCREMENTS_PER_STEP = 1_000_000
"""Most internal increments one communication step may take. The time stepping holds per-increment
arrays of a whole step (measured: about 1.6 kB per increment in internal-cycle mode, 0.3 kB with held
inputs), so a step of 1e9 increments would allocate gigabytes before it failed; 1e6 is 11.6 days at
the default 1 s increment (about 1.6 GB at most). A larger step returns Discard at once."""
INPUT_NAME = {key: name for name, key, _, _ in THERMAL_INPUTS}
"""``ThermalInputs`` field -> FMI name of the input."""
POSITIVE_PARAMETERS = tuple(n for n, *_ in THERMAL_PARAMETERS) + (TIME_INCREMENT, INITIAL_TEMPERATURE)
"""Real parameters that must be finite and > 0 to build the model."""


def _read_only(values: np.ndarray) -> np.ndarray:
    """``values``, no longer writeable: an array a getter hands out or a state keeps cannot change later
    (a setter replaces it with a new one)."""
    values.flags.writeable = False
    return values


class ThermalAdapter(FmuModelAdapter):
    """Thermal FE model of the ball-screw test rig behind the FMI front ends."""

    MODEL_IDENTIFIER = "BallScrewThermal"
    STATE_TAG = b"BallScrewThermal-state-v1\n"
    """Prefix of a serialised FMU state (pickle of the state dict, ThermalState inside follows)."""
    description = ("Thermal finite-element model of a ball-screw drive test rig: spindle, nuts, sockets, tables, "
                   "bearings and supports; heat from bearings and the nut-screw interface (thesis ch. 4)")

    def __init__(self, resources: Path, log: Logger):
        super().__init__(resources, log)
        self._node_counts = {k: len(self.coupling_table[k]) for k in COMPONENTS}
        params = self.rig.thermal_parameters.calibrated
        lo, _ = self.rig.nut_center_range_m()
        measured = FrictionCurve.measured(self.rig)
        self._curve_speeds = measured.speeds_rad_s
        self._curve_torques = _read_only(measured.torques_Nm.copy())
        input_start = {"nut_position_m": lo, "ambient_temperature_K": 293.15}
        cycle_start = {"travel_length_m": 0.5, "max_speed_rad_s": 500.0 * RPM_TO_RAD_S,
                       "acceleration_rad_s2": 3000.0 * RPM_TO_RAD_S, "dwell_s": 0.5, "start_position_m": lo}
        self._values: dict[str, object] = {
            **{name: input_start.get(key, 0.0) for name, key, _, _ in THERMAL_INPUTS},
            **{fmi_name: float(getattr(params, field)) for fmi_name, field, _, _ in THERMAL_PARAMETERS},
            TIME_INCREMENT: 1.0, INITIAL_TEMPERATURE: 293.15, "rig": "", INTERNAL_CYCLE: False,
            **{name: cycle_start[key] for name, key, _, _ in THERMAL_CYCLE_PARAMETERS},
        }
        """Value of every scalar input and parameter, by FMI name."""
        self._model = None
        self._pool_key: tuple | None = None
        self._outputs: dict[str, float] = {}
        self._coupling: dict[str, np.ndarray] = {k: np.full(n, 293.15) for k, n in self._node_counts.items()}
        self._dirty = True
        self._cycle: PendulumCycle | None = None
        self._time = 0.0

    # -- variables (in this order: the FMI 2 value references) ---------------------------------
    def _settable(self, name: str, kind: str, causality: str, description: str, unit: str | None) -> VariableSpec:
        variability = "continuous" if causality == "input" else "fixed"
        return VariableSpec(name, kind, causality, variability, description, getter=lambda: self._values[name],
                            setter=lambda value: self._values.__setitem__(name, value), unit=unit)

    def _output_spec(self, name: str, description: str, getter, unit: str) -> VariableSpec:
        return VariableSpec(name, "Real", "output", "continuous", description, getter=getter, unit=unit)

    def variables(self) -> list[VariableSpec]:
        """Inputs, friction-curve torques, parameters, sensors, heat flows and accounts, the cycle
        outputs, the friction-curve speeds, the coupling temperatures (the FMI 2 order)."""
        curve_size = int(self._curve_speeds.size)
        specs = [self._settable(name, "Real", "input", text, unit) for name, _, unit, text in THERMAL_INPUTS]
        specs += [VariableSpec(f"{FRICTION_CURVE_VARIABLE}.torque", "Real", "input", "continuous",
                              "nut friction torques at the curve speeds (internal-cycle mode; start: the measured "
                              "Stribeck table)", getter=lambda: self._curve_torques, setter=self._set_curve_torques,
                              size=curve_size, unit="N.m",
                              element_description="nut friction torque at the curve speed {i} (internal-cycle mode; "
                                                  "start: the measured Stribeck table)")]
        specs += [self._settable(fmi_name, "Real", "parameter", text, unit) for fmi_name, _, unit, text in THERMAL_PARAMETERS]
        specs += [self._settable(TIME_INCREMENT, "Real", "parameter", "internal time increment", "s"),
                  self._settable(INITIAL_TEMPERATURE, "Real", "parameter", "temperature of all bodies at t = 0", "K"),
                  self._settable("rig", "String", "parameter", "rig YAML file; empty: the embedded rig", None),
                  self._settable(INTERNAL_CYCLE, "Boolean", "parameter", "follow the pendulum cycle of the cycle_* "
                                 "parameters instead of the spindle_speed / nut_position inputs", None)]
        specs += [self._settable(name, "Real", "parameter", text, unit) for name, _, unit, text in THERMAL_CYCLE_PARAMETERS]
        specs += [self._output_spec(key, f"virtual sensor {key}", lambda key=key: self._output(key), "K")
                  for key in SENSOR_NAMES]
        specs += [self._output_spec(fmi_name, text, lambda key=key: self._output(key), unit)
                  for fmi_name, key, unit, text in THERMAL_SCALAR_OUTPUTS]
        (position, _, position_unit, position_text), (speed, _, speed_unit, speed_text) = THERMAL_CYCLE_OUTPUTS
        specs += [self._output_spec(position, position_text, self._cycle_position, position_unit),
                  self._output_spec(speed, speed_text, self._cycle_speed, speed_unit),
                  VariableSpec(f"{FRICTION_CURVE_VARIABLE}.speed", "Real", "output", "constant",
                               "spindle speeds of the nut friction curve (the rig's curve speeds)",
                               getter=lambda: self._curve_speeds, size=curve_size, unit="rad/s",
                               element_description="spindle speed {i} of the nut friction curve (the rig's curve "
                                                   "speeds)")]
        specs += [VariableSpec(f"{comp}.T", "Real", "output", "continuous", f"{comp} coupling node temperatures",
                               getter=lambda comp=comp: self._coupling_values(comp), size=self._node_counts[comp],
                               unit="K", element_description=f"{comp} coupling node {{i}}")
                  for comp in COMPONENTS]
        return specs

    def _set_curve_torques(self, value) -> None:
        torques = np.array(value, dtype=float)
        if torques.shape != self._curve_speeds.shape:
            raise ValueError(f"{FRICTION_CURVE_VARIABLE}.torque of shape {torques.shape}; allowed: "
                             f"{self._curve_speeds.size} torques (one per curve speed)")
        self._curve_torques = _read_only(torques)

    # -- lifecycle ---------------------------------------------------------------------------
    def initialise(self) -> None:
        """Build (or take from the pool) the model for the parameters (ExitInitializationMode)."""
        from .model import ThermalModel

        for name in POSITIVE_PARAMETERS:
            value = self._values[name]
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"parameter {name} = {value!r}; allowed: a finite number > 0")
        rig_text = self._values["rig"]
        rig = self.rig if not rig_text else load_rig(rig_text)
        params = rig.thermal_parameters.calibrated.model_copy(
            update={field: float(self._values[fmi]) for fmi, field, _, _ in THERMAL_PARAMETERS})
        rig_file = Path(rig_text) if rig_text else self.resources / "rig.yaml"
        increment, initial_K = float(self._values[TIME_INCREMENT]), float(self._values[INITIAL_TEMPERATURE])
        self._pool_key = (hashlib.sha256(rig_file.read_bytes()).hexdigest(), tuple(sorted(params.model_dump().items())),
                          increment, initial_K)
        pooled = _MODEL_POOL.get(self._pool_key)
        if pooled:
            self._model = pooled.pop()
            self._model.reset()
        else:
            self._model = ThermalModel(rig, params, time_increment_s=increment, initial_temperature_K=initial_K)
        self._coupling = {k: np.full(n, initial_K) for k, n in self._node_counts.items()}
        self._outputs = {}
        self._time = 0.0
        self._cycle = None
        if self._values[INTERNAL_CYCLE]:
            self._cycle = PendulumCycle(*(float(self._values[name]) for name, _, _, _ in THERMAL_CYCLE_PARAMETERS),
                                        rig.spindle.thread.lead_m)
        self._dirty = True

    def terminate(self) -> None:
        """Keep the last outputs for reading and hand the built model back to the pool."""
        self.refresh()
        if self._model is not None:
            pool = _MODEL_POOL.setdefault(self._pool_key, [])
            if len(pool) < _POOL_SIZE:
                pool.append(self._model)
        self._model = None

    def _bad_input(self, current_time: float) -> str:
        """Error message for the first input this step uses that is not allowed, else ""."""
        held = [name for name, _, _, _ in THERMAL_INPUTS if name != AMBIENT_TEMPERATURE]
        used = [AMBIENT_TEMPERATURE] + ([] if self._cycle is not None else held)
        for name in used:
            value = self._values[name]
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                return f"input {name} = {value!r} at t = {current_time}; allowed: a finite number"
        # the curve is an input in both modes: a non-finite one is refused even where it is not used
        # (docs/fmu.md: Discard for every non-finite input); only the cycle needs it >= 0
        allowed = np.isfinite(self._curve_torques)
        if self._cycle is not None:
            allowed &= self._curve_torques >= 0
        if allowed.all():  # every step asks: the position only when there is one
            return ""
        first = int(np.flatnonzero(~allowed)[0])
        what = "a finite torque >= 0" if self._cycle is not None else "a finite torque"
        return (f"input {FRICTION_CURVE_VARIABLE}.torque[{first + 1}] = {float(self._curve_torques[first])!r} at "
                f"t = {current_time}; allowed: {what}")

    def _too_many_increments(self, step_size: float) -> str:
        """Error message if the step needs more than :data:`MAX_INCREMENTS_PER_STEP` internal
        increments, else "" (checked before anything is allocated)."""
        increment = float(self._values[TIME_INCREMENT])
        count = math.ceil(step_size / increment - 1e-9)
        if count <= MAX_INCREMENTS_PER_STEP:
            return ""
        return (f"communication step size {step_size!r} s is {count:.6g} internal increments of time_increment = "
                f"{increment!r} s; allowed: at most {MAX_INCREMENTS_PER_STEP} increments per step (a step of at "
                f"most {MAX_INCREMENTS_PER_STEP * increment:.6g} s; split it into smaller steps); the step was not made")

    def advance(self, current_time: float, step_size: float) -> bool:
        """One communication step: ``advance`` (``simulate`` without its table) along the cycle
        (internal-cycle mode) or ``step`` with the inputs held (external-input mode); False with an
        error message if it cannot run."""
        if self._model is None:
            self.log("step after terminate: the model was released; allowed: reset and initialise again", True)
            return False
        message = self._too_many_increments(step_size) or self._bad_input(current_time)
        if message:
            self.log(message, True)
            return False
        v = self._values
        try:
            if self._cycle is not None:
                curve = FrictionCurve(self._curve_speeds, self._curve_torques)
                self._model.advance(self._cycle, float(step_size), curve, float(v[AMBIENT_TEMPERATURE]),
                                    cycle_time_offset_s=float(current_time))
            else:
                from .model import ThermalInputs

                self._model.step(float(step_size), ThermalInputs(
                    **{key: float(v[name]) for name, key, _, _ in THERMAL_INPUTS}))
        except Exception as exc:  # noqa: BLE001 - reported as a failed step, never raised to the FMI boundary
            self.log(f"thermal step failed at t = {current_time}: {type(exc).__name__}: {exc}", True)
            return False
        self._time = float(current_time) + float(step_size)
        self._dirty = True
        return True

    # -- outputs -----------------------------------------------------------------------------
    def refresh(self) -> None:
        """Read the model's outputs and coupling temperatures once after each change."""
        if self._dirty and self._model is not None:
            self._outputs = {k: float(v) for k, v in self._model.outputs().items()}
            temps = self._model.coupling_temperatures()
            self._coupling = {k: _read_only(np.array(temps[k], dtype=float)) for k in COMPONENTS}
            self._dirty = False

    def _output(self, key: str) -> float:
        self.refresh()
        if key in self._outputs:
            return self._outputs[key]
        return float(self._values[INITIAL_TEMPERATURE]) if key.startswith("T") else 0.0

    def _coupling_values(self, comp: str) -> np.ndarray:
        self.refresh()
        return self._coupling[comp]

    def _cycle_position(self) -> float:
        if self._cycle is not None:
            return float(self._cycle.nut_position(self._time))
        return float(self._values[INPUT_NAME["nut_position_m"]])

    def _cycle_speed(self) -> float:
        if self._cycle is not None:
            return float(self._cycle.peak_speed_rad_s)
        return abs(float(self._values[INPUT_NAME["spindle_speed_rad_s"]]))

    # -- state: the model's ThermalState and the time of the cycle ---------------------------
    def model_state(self) -> dict:
        """What evolves besides the settable variables: the ThermalState (a deep copy) and the time."""
        return {"thermal": self._model.get_state() if self._model is not None else None, "time": self._time}

    def set_model_state(self, state: dict) -> None:
        self._time = float(state["time"])
        if state["thermal"] is not None and self._model is not None:
            self._model.set_state(state["thermal"])
        self._dirty = True
