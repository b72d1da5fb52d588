"""FMI 2.0 co-simulation slave of the mechanical model (pythonfmu): FMI variables only, no physics.

The physics is ``ballscrew_mechanical.MechanicalModel`` (embedded in the FMU's resources with
``ballscrew_rig``, the rig file ``rig.yaml`` and the coupling-node table ``coupling_nodes.json``
written at build time, so this FMU never imports thermal code). The mapping of the thermal
coupling nodes to the beam elements (thesis §6.3) runs inside.

The model is quasi-static: its outputs follow directly from its inputs (direct feedthrough).
They are solved lazily, when an output is read after an input changed, and in ``fmi2DoStep``.
Per ball the outputs are those of the ball-screw groove contact (thesis Fig. 50); the normal
force is the same on both contacts. ``nut_friction_curve.torque[k]`` is the nut friction torque at
the constant speeds ``nut_friction_curve.speed[k]`` for the current contact state (issue 11; the
thermal FMU's inputs of the same names); ``nut_friction_torque`` is that curve at ``spindle_speed``.
``sensor_displacement`` is what the rig's displacement sensor reads (rig ``displacement_sensor``;
input ``sensor_holder_temperature``), ``displacement`` the MTPlus quantity.

Robustness: non-finite inputs, a step <= 0 or a step before initialisation make ``fmi2DoStep``
return a non-OK status (fmi2Discard, pythonfmu's mapping of a False return) with an error log
message. A solve that fails (no equilibrium, a temperature <= 0 K, a nut outside its travel) logs
an error, sets every output to NaN and ``solver_status`` to 1; the next valid inputs solve again.
A parameter that cannot initialise the model fails ``fmi2ExitInitializationMode``, and a fixed
parameter set after initialisation fails its ``fmi2Set*``, each with one message
(:class:`ballscrew_rig.fmi2_guard.GuardedSlave`: the call is refused with fmi2Error).
"""
from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import get_args

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from ballscrew_rig.fmi2_guard import REFUSAL_VALUE_REFERENCE, GuardedSlave
from ballscrew_rig.fmi_variables import BALL_OUTPUTS
from ballscrew_rig.friction_curve import FRICTION_CURVE_VARIABLE, friction_curve_speeds_rad_s
from ballscrew_rig.rig import load_rig_cached as load_rig
from ballscrew_rig.vocabulary import COUPLING_COMPONENTS as COMPONENTS
from ballscrew_rig.vocabulary import FrictionModel, FrictionParameters, FrictionScaling, LoadJob, MappingMethod

_PRISTINE_MODELS: dict[tuple, object] = {}
"""Never-solved models by (rig, options): a new instance gets a deep copy instead of assembling the
beams again. A never-solved model carries no solver history, so the copy behaves as a new one."""

CHOICES = {"mapping": get_args(MappingMethod), "friction_model": get_args(FrictionModel),
           "friction_parameters": get_args(FrictionParameters), "load_job": get_args(LoadJob),
           "friction_scaling": get_args(FrictionScaling)}
"""String parameters -> their allowed values (ballscrew_rig.vocabulary)."""


def variable_unit(name: str) -> str | None:
    """Unit of an FMI variable of this FMU (read by the FMU builder for modelDescription.xml)."""
    if ".T[" in name or name.endswith("temperature"):
        return "K"
    if name.startswith("ball["):
        key = name.split(".", 1)[1]
        return {n: u for n, _, u, _ in BALL_OUTPUTS}.get(key)
    if name.startswith(f"{FRICTION_CURVE_VARIABLE}."):
        return "N.m" if ".torque[" in name else "rad/s"
    return {"axial_load": "N", "spindle_speed": "rad/s", "nut_position": "m", "preload": "N",
            "displacement": "m", "sensor_displacement": "m", "preload_force": "N", "nut_friction_torque": "N.m",
            "solver_residual": "N"}.get(name)


class BallScrewMechanical(GuardedSlave):
    """Beam / Hertz-contact model of the ball-screw nut system as an FMI 2.0 co-simulation slave."""

    STATE_TAG = b"BallScrewMechanical-state-v1\n"
    """Prefix of a serialised FMU state (pickle follows); a state of another version is refused."""

    author = "ballscrew-cosim"
    description = ("Mechanical model of a preloaded ball-screw nut system: beam elements, Hertzian ball contacts, "
                   "preload spacer, thermal loads from the temperature field, nut friction (thesis §2.3, ch. 5-6)")
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        table = self._coupling_table
        self._nodes = {k: np.asarray(table[k], dtype=float).reshape(-1, 2) for k in COMPONENTS}
        self._n_balls = int(table.get("balls", self._rig.balls_total))
        lo, _ = self._rig.nut_center_range_m()
        self._curve_speeds = friction_curve_speeds_rad_s(self._rig)

        self._temps = {k: np.full(len(v), 293.15) for k, v in self._nodes.items()}
        self.axial_load = 0.0
        self.spindle_speed = 0.0
        self.nut_position = lo
        self.mapping = "weighted_mean_v2"
        self.minimum_nodes = 30
        self.friction_model = "stribeck_table"
        self.friction_parameters = "literature"
        self.friction_scaling = "none"
        self.load_job = "static_implicit"
        self.load_steps = 5
        self.preload = float(self._rig.preload.force_N)
        self.initial_temperature = 293.15
        self.sensor_holder_temperature = 293.15
        self.radial_thermal_expansion = True
        self.ring_compliance = True
        self.rig = ""

        self._model = None
        self._dirty = True
        self._failed_message = ""
        self._result = self._empty_result()

        inp = dict(causality=Fmi2Causality.input, variability=Fmi2Variability.continuous)
        for comp in COMPONENTS:
            for i in range(len(self._nodes[comp])):
                self.register_variable(Real(f"{comp}.T[{i + 1}]", description=f"{comp} coupling node {i + 1}",
                                            start=293.15, getter=lambda c=comp, i=i: float(self._temps[c][i]),
                                            setter=lambda v, c=comp, i=i: self._set_temperature(c, i, v), **inp),
                                       nested=False)
        for name, text in (("axial_load", "external axial load on the test nut"),
                           ("spindle_speed", "signed spindle speed (friction models)"),
                           ("nut_position", "test-nut centre in the spindle frame"),
                           ("sensor_holder_temperature", "temperature of the displacement sensor's holder "
                            "(the master feeds mean(T3, T4), thesis §3.2)")):
            self.register_variable(Real(name, description=text, setter=lambda v, n=name: self._set_input(n, v), **inp))

        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, choices in CHOICES.items():
            self.register_variable(String(name, description="one of " + ", ".join(choices), **par))
        self.register_variable(Integer("minimum_nodes", description="minimum nodes parameter of the mapping (§6.3)", **par))
        self.register_variable(Integer("load_steps", description="partial load steps of the external load", **par))
        self.register_variable(Real("preload", description="preload force of the spacer", **par))
        self.register_variable(Real("initial_temperature", description="uniform temperature of the cold reference "
                                    "state (displacement and sensor reading 0 there)", **par))
        self.register_variable(Boolean("radial_thermal_expansion", description="grooves and balls also expand "
                                       "radially (false: axial thermal loads only, as MTPlus)", **par))
        self.register_variable(Boolean("ring_compliance", description="thick-ring (Lame) radial compliance of nut "
                                       "and screw in series with each ball (false: rigid rings, as MTPlus)", **par))
        self.register_variable(String("rig", description="rig YAML file; empty: the embedded rig", **par))

        out = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                   initial=Fmi2Initial.calculated)
        for name, text in (("displacement", "test nut relative to spindle, 0 at the cold preloaded unloaded state"),
                           ("sensor_displacement", "reading of the rig's displacement sensor, 0 at the same state"),
                           ("preload_force", "force in the preload spacer"),
                           ("nut_friction_torque", "nut friction torque of the chosen friction model"),
                           ("solver_residual", "force residual of the last solve")):
            self.register_variable(Real(name, description=text, getter=lambda n=name: self._scalar(n), **out))
        discrete = dict(out, variability=Fmi2Variability.discrete)
        self.register_variable(Integer("solver_iterations", description="iterations of the last solve",
                                       getter=lambda: self._scalar_int("iterations"), **discrete))
        self.register_variable(Integer("solver_status", description="0: last solve converged, 1: failed",
                                       getter=lambda: self._scalar_int("status"), **discrete))
        for k in range(self._curve_speeds.size):
            self.register_variable(Real(
                f"{FRICTION_CURVE_VARIABLE}.torque[{k + 1}]", description=f"nut friction torque at the curve speed "
                f"{k + 1} for the current contact state", getter=lambda k=k: self._curve(k), **out), nested=False)
        for k in range(self._curve_speeds.size):
            self.register_variable(Real(
                f"{FRICTION_CURVE_VARIABLE}.speed[{k + 1}]", description=f"spindle speed {k + 1} of the nut friction "
                "curve (the rig's curve speeds)", causality=Fmi2Causality.output, variability=Fmi2Variability.constant,
                getter=lambda k=k: float(self._curve_speeds[k])), nested=False)
        for j in range(self._n_balls):
            for fmi_name, key, _, text in BALL_OUTPUTS:
                self.register_variable(Real(f"ball[{j + 1}].{fmi_name}", description=f"ball {j + 1}: {text}",
                                            getter=lambda key=key, j=j: self._ball(key, j), **out), nested=False)

    # -- inputs ------------------------------------------------------------------------------
    def _set_temperature(self, comp: str, i: int, value: float) -> None:
        self._temps[comp][i] = value
        self._dirty = True

    def _set_input(self, name: str, value: float) -> None:
        setattr(self, name, value)
        self._dirty = True

    def _non_finite_input(self) -> str:
        for comp, arr in self._temps.items():
            if not np.all(np.isfinite(arr)):
                i = int(np.flatnonzero(~np.isfinite(arr))[0])
                return f"input {comp}.T[{i + 1}] = {float(arr[i])!r}; allowed: a finite temperature"
        for name in ("axial_load", "spindle_speed", "nut_position", "sensor_holder_temperature"):
            value = getattr(self, name)
            if not math.isfinite(value):
                return f"input {name} = {value!r}; allowed: a finite number"
        return ""

    def _bad_inputs(self) -> str:
        bad = self._non_finite_input()
        if bad:
            return bad
        for comp, arr in self._temps.items():
            if np.any(arr <= 0):
                i = int(np.flatnonzero(arr <= 0)[0])
                return f"input {comp}.T[{i + 1}] = {float(arr[i])!r} K; allowed: a temperature > 0 K"
        return ""

    # -- lifecycle ---------------------------------------------------------------------------
    def initialise(self):
        """Build the model for the parameters; called by fmi2ExitInitializationMode."""
        from .model import MechanicalModel
        from .options import MechanicalOptions

        for name, choices in CHOICES.items():
            if getattr(self, name) not in choices:
                raise ValueError(f"parameter {name} = {getattr(self, name)!r}; allowed: {', '.join(choices)}")
        for name in ("preload", "initial_temperature"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"parameter {name} = {getattr(self, name)!r}; allowed: a finite number > 0")
        rig = self._rig if not self.rig else load_rig(self.rig)
        if float(self.preload) != float(rig.preload.force_N):
            rig = rig.model_copy(update={"preload": rig.preload.model_copy(update={"force_N": float(self.preload)})})
        options = MechanicalOptions(mapping=self.mapping, minimum_nodes=int(self.minimum_nodes),
                                    friction_model=self.friction_model, friction_parameters=self.friction_parameters,
                                    friction_scaling=self.friction_scaling, load_job=self.load_job,
                                    load_steps=int(self.load_steps),
                                    radial_thermal_expansion=bool(self.radial_thermal_expansion),
                                    ring_compliance=bool(self.ring_compliance))
        rig_file = Path(self.rig) if self.rig else self._resources / "rig.yaml"
        key = (rig_file.read_bytes(), float(self.preload), options.model_dump_json())
        if key not in _PRISTINE_MODELS:
            _PRISTINE_MODELS[key] = (MechanicalModel(rig, options, self._nodes), rig)
        pristine, pristine_rig = _PRISTINE_MODELS[key]
        self._model = copy.deepcopy(pristine, memo={id(pristine_rig): pristine_rig})  # the frozen rig is shared
        self._dirty = True

    def advance(self, current_time, step_size):
        """Check the call and the inputs; the outputs are solved when they are read (direct feedthrough)."""
        if self.step_refused(step_size) or self._model is None:
            return False
        bad = self._non_finite_input()
        if bad:
            self._fail(bad)
            self._dirty = False
            return False
        return True

    # -- solving -----------------------------------------------------------------------------
    def _empty_result(self) -> dict:
        nan = float("nan")
        return {"displacement": 0.0, "sensor_displacement": 0.0, "preload_force": float(self._rig.preload.force_N),
                "nut_friction_torque": 0.0, "nut_friction_curve": np.zeros(self._curve_speeds.size),
                "solver_residual": 0.0, "iterations": 0, "status": 0,
                "balls": {key: np.full(self._n_balls, nan) for _, key, _, _ in BALL_OUTPUTS}}

    def _solve_if_needed(self) -> None:
        if not self._dirty or self._model is None:
            return
        self._dirty = False
        bad = self._bad_inputs()
        if bad:
            self._fail(bad)
            return
        try:
            res = self._model.solve({k: v.copy() for k, v in self._temps.items()}, float(self.axial_load),
                                    float(self.spindle_speed), float(self.nut_position),
                                    initial_temperature_K=float(self.initial_temperature),
                                    sensor_holder_temperature_K=float(self.sensor_holder_temperature))
            balls = {}
            for _, key, _, _ in BALL_OUTPUTS:
                arr = np.asarray(getattr(res.balls, key, None) if not isinstance(res.balls, dict)
                                 else res.balls.get(key), dtype=float)
                arr = arr[:, 0] if arr.ndim == 2 else arr.ravel()
                balls[key] = arr
            result = {"displacement": float(res.displacement_m), "preload_force": float(res.preload_force_N),
                      "sensor_displacement": float(res.sensor_displacement_m),
                      "nut_friction_torque": float(res.nut_friction_torque_Nm),
                      "nut_friction_curve": np.array(res.nut_friction_curve_Nm, dtype=float),
                      "solver_residual": float(res.residual_N), "iterations": int(res.iterations), "status": 0,
                      "balls": balls}
        except Exception as exc:  # noqa: BLE001
            self._fail(f"mechanical solve failed: {type(exc).__name__}: {exc}")
            return
        if not (all(math.isfinite(result[k]) for k in ("displacement", "sensor_displacement", "preload_force",
                                                        "nut_friction_torque"))
                and np.all(np.isfinite(result["nut_friction_curve"]))):
            self._fail("mechanical solve gave non-finite results")
            return
        self._failed_message = ""
        self._result = result

    def _fail(self, message: str) -> None:
        self._failed_message = message
        self.log(message, Fmi2Status.error)
        nan = float("nan")
        self._result = {"displacement": nan, "sensor_displacement": nan, "preload_force": nan,
                        "nut_friction_torque": nan, "nut_friction_curve": np.full(self._curve_speeds.size, nan),
                        "solver_residual": nan, "iterations": 0, "status": 1,
                        "balls": {key: np.full(self._n_balls, nan) for _, key, _, _ in BALL_OUTPUTS}}

    def get_real(self, vrs):
        self._solve_if_needed()
        return super().get_real(vrs)

    def get_integer(self, vrs):
        if list(vrs) != [REFUSAL_VALUE_REFERENCE]:  # the loader reads it after every fmi2Set*: no solve
            self._solve_if_needed()
        return super().get_integer(vrs)

    def undefined_outputs_reason(self) -> str:
        """A coupling temperature <= 0 K: refused by the solve (``solver_status = 1``, NaN outputs, the
        error logged) but not by the step, because it is what FMPy's SSP runner connects before the
        first exchange (docs/fmu.md, SSP)."""
        return self._bad_inputs()

    def _scalar(self, name: str) -> float:
        return float(self._result[name])

    def _scalar_int(self, name: str) -> int:
        return int(self._result[name])

    def _curve(self, k: int) -> float:
        return float(self._result["nut_friction_curve"][k])

    def _ball(self, key: str, j: int) -> float:
        arr = self._result["balls"][key]
        return float(arr[j]) if j < arr.size else float("nan")

    # -- state: inputs, last result and the model's warm-start vectors (bit-for-bit rollback) ---
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["_temps"] = {k: v.copy() for k, v in self._temps.items()}
        state["_result"] = copy.deepcopy(self._result)
        state["_dirty"] = self._dirty
        state["_failed_message"] = self._failed_message
        state["_model_state"] = capture_model_state(self._model) if self._model is not None else None
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        temps = state.pop("_temps", None)
        result = state.pop("_result", None)
        dirty = state.pop("_dirty", True)
        failed = state.pop("_failed_message", "")
        model_state = state.pop("_model_state", None)
        super()._set_fmu_state({k: v for k, v in self.without_outputs(state).items() if ".T[" not in k})
        if temps is not None:
            self._temps = {k: np.array(v, dtype=float) for k, v in temps.items()}
        if model_state is not None and self._model is not None:
            restore_model_state(self._model, model_state)
        if result is not None:
            self._result = copy.deepcopy(result)
            self._dirty = bool(dirty)
            self._failed_message = failed
        else:
            self._dirty = True

    @staticmethod
    def picklable_state(state: dict) -> dict:
        model_state = state.get("_model_state")
        if model_state is not None:  # configurations hold SuperLU factors (not picklable): by key
            state["_model_state"] = dict(model_state, configs=[(key, None) for key, _ in model_state["configs"]])
        return state


def capture_model_state(model) -> dict:
    """What evolves in a ``MechanicalModel`` between solves: the configurations (per nut position;
    shared, they are rebuilt identically) and their warm-start vectors, and the last preload state.
    Newton starts from these, so restoring them makes the next solve bit for bit the same."""
    configs = list(model._configs.items())
    return {"configs": configs,
            "u_warm": [None if cfg.u_warm is None else cfg.u_warm.copy() for _, cfg in configs],
            "last_state": copy.deepcopy(model._last_state)}


def restore_model_state(model, state: dict) -> None:
    """Restore :func:`capture_model_state` (the state stays usable for another restore).

    A deserialised state names its configurations by key only: those the instance still has are
    restored exactly; one it no longer has is rebuilt on demand (its preload equilibrium then starts
    from another vector, equal to Newton's force tolerance, not bit for bit)."""
    configs = {}
    for (key, cfg), u in zip(state["configs"], state["u_warm"]):
        cfg = cfg if cfg is not None else model._configs.get(key)
        if cfg is None:
            continue
        cfg.u_warm = None if u is None else u.copy()
        configs[key] = cfg
    model._configs = configs
    model._last_state = copy.deepcopy(state["last_state"])
