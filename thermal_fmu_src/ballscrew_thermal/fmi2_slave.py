"""FMI 2.0 co-simulation slave of the thermal model (pythonfmu): FMI variables only, no physics.

The physics is ``ballscrew_thermal.ThermalModel`` (embedded next to this file in the FMU's
resources, with ``ballscrew_rig``, the rig file ``rig.yaml`` and the coupling-node table
``coupling_nodes.json``). Units: SI (declared in modelDescription.xml by ``ballscrew build-fmus``).

Robustness: a non-finite input, a step <= 0 or a step before initialisation makes ``fmi2DoStep``
return a non-OK status (pythonfmu maps a False return to fmi2Discard) with an error log message;
the instance stays usable. A parameter that cannot initialise the model (non-finite or <= 0)
fails ``fmi2ExitInitializationMode``,
and a fixed parameter set after initialisation fails its ``fmi2Set*``, each with one message
(:class:`ballscrew_rig.fmi2_guard.GuardedSlave`: the call is refused with fmi2Error).

Two ways to feed the model:

* Internal-cycle mode (parameter ``internal_cycle = true``), the exact discretisation: the slave
  follows the pendulum cycle of the ``cycle_*`` parameters itself and every ``do_step`` is
  ``ThermalModel.simulate`` over the step with ``cycle_time_offset_s`` = the communication point,
  the one discretisation of an operating cycle the ``ballscrew`` master and the calibration use
  (the swept nut path, the time integral of M(|omega(t)|) |omega(t)| over every increment). The
  nut friction torque is the curve of the inputs ``nut_friction_curve.torque[k]`` [N m] at the
  constant outputs ``nut_friction_curve.speed[k]`` [rad/s] (linear between them, held beyond the
  last); their start values are the rig's measured Stribeck table sampled at the curve speeds
  (``FrictionCurve.measured``: the table exactly), so a standalone run uses the measured curve and
  a connected mechanical FMU can feed its load-dependent curve.
* External-input mode (``internal_cycle = false``), for users' own co-simulations: the inputs
  ``spindle_speed``, ``nut_position`` and ``nut_friction_torque`` are held constant over each
  communication step (the held-input discretisation, ``ThermalModel.step``): heat M omega at the
  held speed, the nut at rest at the held position. It converges to the cycle's as the step shrinks;
  internal-cycle mode is exact for any step.
"""
from __future__ import annotations

import copy
import hashlib
import math
from pathlib import Path

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from ballscrew_rig import PendulumCycle
from ballscrew_rig.fmi2_guard import GuardedSlave
from ballscrew_rig.friction_curve import FRICTION_CURVE_VARIABLE, FrictionCurve
from ballscrew_rig.fmi_variables import THERMAL_PARAMETERS, THERMAL_SCALAR_OUTPUTS
from ballscrew_rig.rig import load_rig_cached as load_rig
from ballscrew_rig.units import RPM_TO_RAD_S
from ballscrew_rig.vocabulary import COUPLING_COMPONENTS as COMPONENTS
from ballscrew_rig.vocabulary import SENSOR_NAMES

_MODEL_POOL: dict[tuple, list] = {}
"""Built models of terminated instances, by (rig, parameters, increment, initial temperature).

Building the FE model (meshes, matrices, factorisation) takes seconds; a new instance with the
same parameters takes a pooled model and resets it to its initial state instead."""
_POOL_SIZE = 2
PARAMETER_FIELDS = THERMAL_PARAMETERS
SCALAR_OUTPUTS = THERMAL_SCALAR_OUTPUTS


def variable_unit(name: str) -> str | None:
    """Unit of an FMI variable of this FMU (read by the FMU builder for modelDescription.xml)."""
    if name.startswith("T") and name[1:].isdigit() or name.endswith("temperature") or ".T[" in name:
        return "K"
    units = {"spindle_speed": "rad/s", "nut_position": "m", "cycle_nut_position": "m", "cycle_peak_speed": "rad/s", "nut_friction_torque": "N.m",
             "time_increment": "s", "cycle_travel_length": "m", "cycle_max_speed": "rad/s",
             "cycle_acceleration": "rad/s2", "cycle_dwell": "s", "cycle_start_position": "m"}
    if name.startswith(f"{FRICTION_CURVE_VARIABLE}.torque["):
        return "N.m"
    if name.startswith(f"{FRICTION_CURVE_VARIABLE}.speed["):
        return "rad/s"
    units.update({n: u for n, _, u, _ in PARAMETER_FIELDS})
    units.update({n: u for n, _, u, _ in SCALAR_OUTPUTS})
    return units.get(name)


class BallScrewThermal(GuardedSlave):
    """Thermal FE model of the ball-screw test rig as an FMI 2.0 co-simulation slave."""

    STATE_TAG = b"BallScrewThermal-state-v1\n"
    """Prefix of a serialised FMU state (pickle of the state dict, ThermalState inside follows)."""

    author = "ballscrew-cosim"
    description = ("Thermal finite-element model of a ball-screw drive test rig: spindle, nuts, sockets, tables, "
                   "bearings and supports; heat from bearings and the nut-screw interface (thesis ch. 4)")
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._node_counts = {k: len(self._coupling_table[k]) for k in COMPONENTS}
        params = self._rig.thermal_parameters.calibrated
        lo, _ = self._rig.nut_center_range_m()

        # inputs
        self.spindle_speed = 0.0
        self.nut_position = lo
        self.nut_friction_torque = 0.0
        self.ambient_temperature = 293.15
        # parameters
        for fmi_name, field, _, _ in PARAMETER_FIELDS:
            setattr(self, fmi_name, float(getattr(params, field)))
        self.time_increment = 1.0
        self.initial_temperature = 293.15
        self.rig = ""
        self.internal_cycle = False
        measured = FrictionCurve.measured(self._rig)
        self._curve_speeds = measured.speeds_rad_s
        self._curve_torques = measured.torques_Nm.copy()
        self.cycle_travel_length = 0.5
        self.cycle_max_speed = 500.0 * RPM_TO_RAD_S
        self.cycle_acceleration = 3000.0 * RPM_TO_RAD_S
        self.cycle_dwell = 0.5
        self.cycle_start_position = lo

        self._model = None
        self._inputs_type = None
        self._outputs: dict[str, float] = {}
        self._coupling: dict[str, np.ndarray] = {k: np.full(n, 293.15) for k, n in self._node_counts.items()}
        self._dirty = True
        self._cycle = None

        inp = dict(causality=Fmi2Causality.input, variability=Fmi2Variability.continuous)
        self.register_variable(Real("spindle_speed", description="signed spindle speed", **inp))
        self.register_variable(Real("nut_position", description="test-nut centre in the spindle frame", **inp))
        self.register_variable(Real("nut_friction_torque", description="nut friction torque", **inp))
        self.register_variable(Real("ambient_temperature", description="ambient air temperature", **inp))
        for k in range(self._curve_speeds.size):
            self.register_variable(Real(
                f"{FRICTION_CURVE_VARIABLE}.torque[{k + 1}]", description=f"nut friction torque at the curve speed "
                f"{k + 1} (internal-cycle mode; start: the measured Stribeck table)",
                getter=lambda k=k: float(self._curve_torques[k]),
                setter=lambda value, k=k: self._curve_torques.__setitem__(k, value), **inp), nested=False)
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for fmi_name, _, _, text in PARAMETER_FIELDS:
            self.register_variable(Real(fmi_name, description=text, **par))
        self.register_variable(Real("time_increment", description="internal time increment", **par))
        self.register_variable(Real("initial_temperature", description="temperature of all bodies at t = 0", **par))
        self.register_variable(String("rig", description="rig YAML file; empty: the embedded rig", **par))
        self.register_variable(Boolean("internal_cycle", description="follow the pendulum cycle of the cycle_* "
                                       "parameters instead of the spindle_speed / nut_position inputs", **par))
        for name, text in (("cycle_travel_length", "stroke of the internal cycle"),
                           ("cycle_max_speed", "maximum speed of the internal cycle"),
                           ("cycle_acceleration", "acceleration of the internal cycle"),
                           ("cycle_dwell", "dwell at each reversal of the internal cycle"),
                           ("cycle_start_position", "test-nut centre at t = 0 of the internal cycle")):
            self.register_variable(Real(name, description=text, **par))

        out = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                   initial=Fmi2Initial.calculated)
        for key in SENSOR_NAMES:
            self.register_variable(Real(key, description=f"virtual sensor {key}",
                                        getter=lambda key=key: self._output(key), **out))
        for fmi_name, key, _, text in SCALAR_OUTPUTS:
            self.register_variable(Real(fmi_name, description=text, getter=lambda key=key: self._output(key), **out))
        self._time = 0.0
        self.register_variable(Real("cycle_nut_position", description="test-nut centre at the current time (internal "
                                    "cycle; else the nut_position input), for the mechanical FMU",
                                    getter=self._cycle_position, **out))
        self.register_variable(Real("cycle_peak_speed", description="peak spindle speed of the internal cycle (else "
                                    "|spindle_speed|): the speed at which the mechanics evaluates friction",
                                    getter=self._cycle_speed, **out))
        for k in range(self._curve_speeds.size):
            self.register_variable(Real(
                f"{FRICTION_CURVE_VARIABLE}.speed[{k + 1}]", description=f"spindle speed {k + 1} of the nut friction "
                "curve (the rig's curve speeds)", causality=Fmi2Causality.output, variability=Fmi2Variability.constant,
                getter=lambda k=k: float(self._curve_speeds[k])), nested=False)
        for comp in COMPONENTS:
            for i in range(self._node_counts[comp]):
                self.register_variable(Real(f"{comp}.T[{i + 1}]", description=f"{comp} coupling node {i + 1}",
                                            getter=lambda comp=comp, i=i: self._coupling_value(comp, i), **out),
                                       nested=False)

    # -- lifecycle ---------------------------------------------------------------------------
    def initialise(self):
        """Build (or take from the pool) the model for the parameters; called by fmi2ExitInitializationMode."""
        from .model import ThermalInputs, ThermalModel

        for name in [n for n, *_ in PARAMETER_FIELDS] + ["time_increment", "initial_temperature"]:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"parameter {name} = {value!r}; allowed: a finite number > 0")
        rig = self._rig if not self.rig else load_rig(self.rig)
        params = rig.thermal_parameters.calibrated.model_copy(
            update={field: float(getattr(self, fmi)) for fmi, field, _, _ in PARAMETER_FIELDS})
        rig_file = Path(self.rig) if self.rig else self._resources / "rig.yaml"
        self._pool_key = (hashlib.sha256(rig_file.read_bytes()).hexdigest(), tuple(sorted(params.model_dump().items())),
                          float(self.time_increment), float(self.initial_temperature))
        pooled = _MODEL_POOL.get(self._pool_key)
        if pooled:
            self._model = pooled.pop()
            self._model.reset()
        else:
            self._model = ThermalModel(rig, params, time_increment_s=float(self.time_increment),
                                       initial_temperature_K=float(self.initial_temperature))
        self._coupling = {k: np.full(n, float(self.initial_temperature)) for k, n in self._node_counts.items()}
        self._outputs = {}
        self._inputs_type = ThermalInputs
        if self.internal_cycle:
            self._cycle = PendulumCycle(self.cycle_travel_length, self.cycle_max_speed, self.cycle_acceleration,
                                        self.cycle_dwell, self.cycle_start_position, rig.spindle.thread.lead_m)
        self._dirty = True

    def terminate(self):
        """Keep the last outputs for reading and hand the built model back to the pool."""
        self._refresh()
        if self._model is not None:
            pool = _MODEL_POOL.setdefault(self._pool_key, [])
            if len(pool) < _POOL_SIZE:
                pool.append(self._model)
        self._model = None
        self._initialized = False

    def advance(self, current_time, step_size):
        if self.step_refused(step_size) or self._model is None:
            return False
        used = ["ambient_temperature"]
        used += [] if self.internal_cycle else ["spindle_speed", "nut_position"]
        used += [] if self.internal_cycle else ["nut_friction_torque"]
        for name in used:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                self.log(f"input {name} = {value!r} at t = {current_time}; allowed: a finite number", Fmi2Status.error)
                return False
        if self.internal_cycle:
            bad = np.flatnonzero(~(np.isfinite(self._curve_torques) & (self._curve_torques >= 0)))
            if bad.size:
                self.log(f"input {FRICTION_CURVE_VARIABLE}.torque[{bad[0] + 1}] = {self._curve_torques[bad[0]]!r} at "
                         f"t = {current_time}; allowed: a finite torque >= 0", Fmi2Status.error)
                return False
        try:
            if self.internal_cycle:
                curve = FrictionCurve(self._curve_speeds, self._curve_torques.copy())
                self._model.simulate(self._cycle, float(step_size), curve, float(self.ambient_temperature),
                                     record_every_s=float(step_size), cycle_time_offset_s=float(current_time))
            else:
                self._model.step(float(step_size), self._inputs_type(
                    float(self.spindle_speed), float(self.nut_position), float(self.nut_friction_torque),
                    float(self.ambient_temperature)))
        except Exception as exc:  # noqa: BLE001
            self.log(f"thermal step failed at t = {current_time}: {type(exc).__name__}: {exc}", Fmi2Status.error)
            return False
        self._time = float(current_time) + float(step_size)
        self._dirty = True
        return True

    def _cycle_position(self) -> float:
        if self.internal_cycle and self._cycle is not None:
            return float(self._cycle.nut_position(self._time))
        return float(self.nut_position)

    def _cycle_speed(self) -> float:
        if self.internal_cycle and self._cycle is not None:
            return float(self._cycle.peak_speed_rad_s)
        return abs(float(self.spindle_speed))

    # -- outputs -----------------------------------------------------------------------------
    def _refresh(self):
        if self._dirty and self._model is not None:
            self._outputs = {k: float(v) for k, v in self._model.outputs().items()}
            temps = self._model.coupling_temperatures()
            self._coupling = {k: np.asarray(temps[k], dtype=float) for k in COMPONENTS}
            self._dirty = False

    def _output(self, key: str) -> float:
        self._refresh()
        if key in self._outputs:
            return self._outputs[key]
        return float(self.initial_temperature) if key.startswith("T") else 0.0

    def _coupling_value(self, comp: str, i: int) -> float:
        self._refresh()
        return float(self._coupling[comp][i])

    def get_real(self, vrs):
        self._refresh()
        return super().get_real(vrs)

    # -- state: every variable, the model's ThermalState and the slave's time ----------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["_model_state"] = copy.deepcopy(self._model.get_state()) if self._model is not None else None
        state["_time"] = self._time
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        model_state = state.pop("_model_state", None)
        time_s = state.pop("_time", None)
        super()._set_fmu_state(self.without_outputs(state))
        if time_s is not None:
            self._time = float(time_s)
        if model_state is not None and self._model is not None:
            self._model.set_state(copy.deepcopy(model_state))
        self._dirty = True

