"""The mechanical FMU's model adapter (thesis §2.3, ch. 5-6): its FMI variables and lifecycle, once for
FMI 2.0 and FMI 3.0 (front ends ``fmi2_slave``, ``fmi3_slave``; no FMI library here).

The model is quasi-static (direct feedthrough): the outputs are solved lazily, when one is read after an
input changed. The array sizes (coupling temperatures, balls, friction-curve speeds, beam elements
``<body>.element_T``) are fixed by the embedded rig and coupling table; a ``rig`` parameter with other
sizes is refused at initialisation. A failed solve logs an error, sets every output to NaN and
``solver_status`` to 1; the next valid inputs solve again.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import get_args

import numpy as np
from ballscrew_rig.friction_curve import (
    FRICTION_CURVE_VARIABLE,
    friction_curve_speeds_rad_s,
)
from ballscrew_rig.rig import load_rig_cached as load_rig
from ballscrew_rig.vocabulary import COUPLING_COMPONENTS as COMPONENTS
from ballscrew_rig.vocabulary import (
    FrictionModel,
    FrictionParameters,
    FrictionScaling,
    LoadJob,
    MappingMethod,
)
from ballscrew_slave.adapter import FmuModelAdapter, Logger
from ballscrew_slave.spec import VariableSpec
from ballscrew_slave.variables import (
    BALL_OUTPUTS,
    INITIAL_TEMPERATURE,
    MECHANICAL_OPERATING_INPUTS,
    MECHANICAL_SCALAR_OUTPUTS,
    MECHANICAL_SOLVER_OUTPUTS,
    PRELOAD,
)

_PRISTINE_MODELS: dict[tuple, object] = {}
"""Never-solved models by (rig, options): a new instance gets a deep copy instead of assembling the
beams again. A never-solved model carries no solver history, so the copy behaves as a new one."""

CHOICES = {"mapping": get_args(MappingMethod), "friction_model": get_args(FrictionModel),
           "friction_parameters": get_args(FrictionParameters), "load_job": get_args(LoadJob),
           "friction_scaling": get_args(FrictionScaling)}
"""String parameters -> their allowed values (ballscrew_rig.vocabulary)."""

START_TEMPERATURE_K = 293.15
"""Start value of the temperature inputs and of ``initial_temperature`` [K]."""


def _pristine_model(rig_file: Path, rig, preload_N: float, options, nodes: dict):
    """The never-solved model for (rig file, preload, options), built once per process (see
    :data:`_PRISTINE_MODELS`), and the rig it was built with."""
    from .model import MechanicalModel

    key = (rig_file.read_bytes(), float(preload_N), options.model_dump_json())
    if key not in _PRISTINE_MODELS:
        _PRISTINE_MODELS[key] = (MechanicalModel(rig, options, nodes), rig)
    return _PRISTINE_MODELS[key]


def element_counts(model) -> dict[str, int]:
    """Beam elements per body of a ``MechanicalModel`` (the sizes of ``<body>.element_T``)."""
    return {name: len(model.bodies[name].sections) for name in COMPONENTS}


class MechanicalAdapter(FmuModelAdapter):
    """Beam / Hertz-contact model of the ball-screw nut system behind an FMI co-simulation front end."""

    MODEL_IDENTIFIER = "BallScrewMechanical"
    STATE_TAG = b"BallScrewMechanical-state-v1\n"
    """Prefix of a serialised FMU state (pickle follows); a state of another version is refused."""
    description = ("Mechanical model of a preloaded ball-screw nut system: beam elements, Hertzian ball contacts, "
                   "preload spacer, thermal loads from the temperature field, nut friction (thesis §2.3, ch. 5-6)")

    def __init__(self, resources: Path, log: Logger):
        super().__init__(resources, log)
        table = self.coupling_table
        self._nodes = {k: np.asarray(table[k], dtype=float).reshape(-1, 2) for k in COMPONENTS}
        self._n_balls = int(table.get("balls", self.rig.balls_total))
        self._curve_speeds = friction_curve_speeds_rad_s(self.rig)
        lo, _ = self.rig.nut_center_range_m()

        self._temps = {k: np.full(len(v), START_TEMPERATURE_K) for k, v in self._nodes.items()}
        start = {"nut_position_m": lo, "sensor_holder_temperature_K": START_TEMPERATURE_K}
        self._inputs = {name: start.get(key, 0.0) for name, key, _, _ in MECHANICAL_OPERATING_INPUTS}
        self._parameters = {"mapping": "weighted_mean_v2", "friction_model": "stribeck_table",
                            "friction_parameters": "literature", "load_job": "static_implicit",
                            "friction_scaling": "none", "minimum_nodes": 30, "load_steps": 5,
                            PRELOAD: float(self.rig.preload.force_N), INITIAL_TEMPERATURE: START_TEMPERATURE_K,
                            "radial_thermal_expansion": True, "ring_compliance": True, "rig": ""}
        # the element counts are the embedded rig's (the FMU's array sizes): from the pristine model of
        # the default parameters, which the usual initialisation then copies
        pristine, _ = _pristine_model(self.resources / "rig.yaml", self.rig, self._parameters[PRELOAD],
                                      self._options(), self._nodes)
        self._n_elements = element_counts(pristine)

        self._model = None
        self._dirty = True
        self._failed_message = ""
        self._result = self._empty_result()

    # -- variables (FMI 2 value references follow this order) --------------------------------
    def variables(self) -> list[VariableSpec]:
        specs = [VariableSpec(
            f"{comp}.T", "Real", "input", "continuous", f"{comp} coupling node temperatures",
            getter=lambda c=comp: self._temps[c], setter=lambda v, c=comp: self._set_temperatures(c, v),
            size=len(self._nodes[comp]), unit="K", element_description=f"{comp} coupling node {{i}}")
            for comp in COMPONENTS]
        specs += [VariableSpec(name, "Real", "input", "continuous", text, getter=lambda n=name: self._inputs[n],
                               setter=lambda v, n=name: self._set_input(n, v), unit=unit)
                  for name, _, unit, text in MECHANICAL_OPERATING_INPUTS]
        specs += [self._parameter(name, "String", "one of " + ", ".join(choices)) for name, choices in CHOICES.items()]
        specs += [self._parameter("minimum_nodes", "Integer", "minimum nodes parameter of the mapping (§6.3)"),
                  self._parameter("load_steps", "Integer", "partial load steps of the external load"),
                  self._parameter(PRELOAD, "Real", "preload force of the spacer", "N"),
                  self._parameter(INITIAL_TEMPERATURE, "Real", "uniform temperature of the cold reference state "
                                  "(displacement and sensor reading 0 there)", "K"),
                  self._parameter("radial_thermal_expansion", "Boolean", "grooves and balls also expand radially "
                                  "(false: axial thermal loads only, as MTPlus)"),
                  self._parameter("ring_compliance", "Boolean", "thick-ring (Lame) radial compliance of nut and "
                                  "screw in series with each ball (false: rigid rings, as MTPlus)"),
                  self._parameter("rig", "String", "rig YAML file; empty: the embedded rig")]
        specs += [VariableSpec(name, "Real", "output", "continuous", text, getter=lambda n=name: self._scalar(n),
                               unit=unit, initial="calculated") for name, _, unit, text in MECHANICAL_SCALAR_OUTPUTS]
        specs += [VariableSpec(name, "Integer", "output", "discrete", text, getter=lambda key=key: self._result[key],
                               initial="calculated") for name, key, _, text in MECHANICAL_SOLVER_OUTPUTS]
        n_curve = self._curve_speeds.size
        specs += [VariableSpec(
            f"{FRICTION_CURVE_VARIABLE}.torque", "Real", "output", "continuous",
            "nut friction torque at the curve speeds for the current contact state",
            getter=lambda: self._result["nut_friction_curve"], size=n_curve, unit="N.m", initial="calculated",
            element_description="nut friction torque at the curve speed {i} for the current contact state"),
            VariableSpec(
            f"{FRICTION_CURVE_VARIABLE}.speed", "Real", "output", "constant",
            "spindle speeds of the nut friction curve (the rig's curve speeds)",
            getter=lambda: self._curve_speeds, size=n_curve, unit="rad/s",
            element_description="spindle speed {i} of the nut friction curve (the rig's curve speeds)")]
        specs += [VariableSpec(
            f"ball.{fmi_name}", "Real", "output", "continuous", f"per ball: {text}",
            getter=lambda key=key: self._result["balls"][key], size=self._n_balls, unit=unit, initial="calculated",
            element_name=f"ball[{{i}}].{fmi_name}", element_description=f"ball {{i}}: {text}")
            for fmi_name, key, unit, text in BALL_OUTPUTS]
        specs += [VariableSpec(
            f"{comp}.element_T", "Real", "output", "continuous",
            f"{comp} beam element temperatures mapped from the coupling nodes (§6.3)",
            getter=lambda c=comp: self._result["element_T"][c], size=self._n_elements[comp], unit="K",
            initial="calculated", element_description=f"{comp} beam element {{i}}: temperature mapped from the "
            "coupling nodes (§6.3)") for comp in COMPONENTS]
        return specs

    def _parameter(self, name: str, kind, description: str, unit: str | None = None) -> VariableSpec:
        return VariableSpec(name, kind, "parameter", "fixed", description, getter=lambda: self._parameters[name],
                            setter=lambda v: self._parameters.__setitem__(name, v), unit=unit)

    # -- inputs ------------------------------------------------------------------------------
    def _set_temperatures(self, comp: str, values: np.ndarray) -> None:
        self._temps[comp] = values
        self._dirty = True

    def _set_input(self, name: str, value: float) -> None:
        self._inputs[name] = value
        self._dirty = True

    def _non_finite_input(self) -> str:
        """"input name = value; allowed: ..." of the first input that is not finite, else "" (every
        step and solve asks: all values at once first, the one to name only when there is one)."""
        if (all(np.isfinite(arr).all() for arr in self._temps.values())
                and all(map(math.isfinite, self._inputs.values()))):
            return ""
        for comp, arr in self._temps.items():
            if not np.isfinite(arr).all():
                i = int(np.flatnonzero(~np.isfinite(arr))[0])
                return f"input {comp}.T[{i + 1}] = {float(arr[i])!r}; allowed: a finite temperature"
        for name, value in self._inputs.items():
            if not math.isfinite(value):
                return f"input {name} = {value!r}; allowed: a finite number"
        return ""

    def _bad_inputs(self) -> str:
        bad = self._non_finite_input()
        if bad:
            return bad
        for comp, arr in self._temps.items():
            if arr.size and arr.min() <= 0:
                i = int(np.flatnonzero(arr <= 0)[0])
                return f"input {comp}.T[{i + 1}] = {float(arr[i])!r} K; allowed: a temperature > 0 K"
        return ""

    # -- lifecycle ---------------------------------------------------------------------------
    def _options(self):
        from .options import MechanicalOptions

        p = self._parameters
        return MechanicalOptions(mapping=p["mapping"], minimum_nodes=int(p["minimum_nodes"]),
                                 friction_model=p["friction_model"], friction_parameters=p["friction_parameters"],
                                 friction_scaling=p["friction_scaling"], load_job=p["load_job"],
                                 load_steps=int(p["load_steps"]),
                                 radial_thermal_expansion=bool(p["radial_thermal_expansion"]),
                                 ring_compliance=bool(p["ring_compliance"]))

    def initialise(self) -> None:
        """Build the model for the parameters (a copy of the pristine one); called by fmiExitInitializationMode."""
        p = self._parameters
        for name, choices in CHOICES.items():
            if p[name] not in choices:
                raise ValueError(f"parameter {name} = {p[name]!r}; allowed: {', '.join(choices)}")
        for name in (PRELOAD, INITIAL_TEMPERATURE):
            if not (math.isfinite(p[name]) and p[name] > 0):
                raise ValueError(f"parameter {name} = {p[name]!r}; allowed: a finite number > 0")
        rig = self.rig if not p["rig"] else load_rig(p["rig"])
        if float(p[PRELOAD]) != float(rig.preload.force_N):
            rig = rig.model_copy(update={"preload": rig.preload.model_copy(update={"force_N": float(p[PRELOAD])})})
        rig_file = Path(p["rig"]) if p["rig"] else self.resources / "rig.yaml"
        pristine, pristine_rig = _pristine_model(rig_file, rig, p[PRELOAD], self._options(), self._nodes)
        self._check_sizes(pristine)
        self._model = copy.deepcopy(pristine, memo={id(pristine_rig): pristine_rig})  # the frozen rig is shared
        self._dirty = True

    def _check_sizes(self, model) -> None:
        """The FMU's arrays have the embedded rig's sizes: refuse a ``rig`` parameter whose model differs."""
        have = {**{f"{k}.element_T": n for k, n in element_counts(model).items()},
                f"{FRICTION_CURVE_VARIABLE}.speed": model.curve_speeds_rad_s.size, "ball.*": model.n_balls}
        want = {**{f"{k}.element_T": n for k, n in self._n_elements.items()},
                f"{FRICTION_CURVE_VARIABLE}.speed": self._curve_speeds.size, "ball.*": self._n_balls}
        if have != want:
            raise ValueError(f"parameter rig = {self._parameters['rig']!r}: its model has the array sizes {have}; "
                             f"allowed: a rig with the sizes this FMU was built with, {want} (or an FMU built "
                             "for that rig: ballscrew build-fmus --rig)")

    def advance(self, current_time: float, step_size: float) -> bool:
        """Check the inputs; the outputs are solved when they are read (direct feedthrough)."""
        bad = self._non_finite_input()
        if bad:
            self._fail(bad)
            self._dirty = False
            return False
        return True

    # -- solving -----------------------------------------------------------------------------
    def _nan_result(self) -> dict:
        nan = float("nan")
        return {"balls": {key: np.full(self._n_balls, nan) for _, key, _, _ in BALL_OUTPUTS},
                "element_T": {k: np.full(n, nan) for k, n in self._n_elements.items()}}

    def _empty_result(self) -> dict:
        """The outputs before the first solve: no load, no balls, no element temperatures yet."""
        preload = float(self.rig.preload.force_N)
        return {**{name: preload if key == "preload_force_N" else 0.0 for name, key, _, _ in MECHANICAL_SCALAR_OUTPUTS},
                "nut_friction_curve": np.zeros(self._curve_speeds.size), "iterations": 0, "status": 0,
                **self._nan_result()}

    def refresh(self) -> None:
        """Solve if an input changed since the last solve (and the model is built)."""
        if not self._dirty or self._model is None:
            return
        self._dirty = False
        bad = self._bad_inputs()
        if bad:
            self._fail(bad)
            return
        try:
            inputs = {key: float(self._inputs[name]) for name, key, _, _ in MECHANICAL_OPERATING_INPUTS}
            res = self._model.solve({k: v.copy() for k, v in self._temps.items()},
                                    initial_temperature_K=float(self._parameters[INITIAL_TEMPERATURE]), **inputs)
            balls = {}
            for _, key, _, _ in BALL_OUTPUTS:
                arr = np.asarray(getattr(res.balls, key), dtype=float)
                balls[key] = arr[:, 0] if arr.ndim == 2 else arr.ravel()  # column 0: the ball-screw contact
            result = {**{name: float(getattr(res, key)) for name, key, _, _ in MECHANICAL_SCALAR_OUTPUTS},
                      "nut_friction_curve": np.array(res.nut_friction_curve_Nm, dtype=float),
                      "iterations": int(res.iterations), "status": 0,
                      "balls": balls,
                      "element_T": {k: np.array(res.element_temperatures_K[k], dtype=float) for k in COMPONENTS}}
        except Exception as exc:  # noqa: BLE001
            self._fail(f"mechanical solve failed: {type(exc).__name__}: {exc}")
            return
        # the solver residual is a diagnostic, not checked
        if not (all(math.isfinite(result[name]) for name, key, _, _ in MECHANICAL_SCALAR_OUTPUTS if key != "residual_N")
                and np.all(np.isfinite(result["nut_friction_curve"]))):
            self._fail("mechanical solve gave non-finite results")
            return
        self._failed_message = ""
        self._result = result

    def _scalar(self, name: str) -> float:
        return float(self._result[name])

    def _fail(self, message: str) -> None:
        self._failed_message = message
        self.log(message, True)
        nan = float("nan")
        self._result = {**{name: nan for name, _, _, _ in MECHANICAL_SCALAR_OUTPUTS},
                        "nut_friction_curve": np.full(self._curve_speeds.size, nan), "iterations": 0, "status": 1,
                        **self._nan_result()}

    def undefined_outputs_reason(self) -> str:
        """A coupling temperature <= 0 K: refused by the solve (``solver_status = 1``, NaN outputs, the
        error logged) but not by the step, because it is what FMPy's SSP runner connects before the
        first exchange (docs/fmu.md, SSP)."""
        return self._bad_inputs()

    # -- state: last result and the model's warm-start vectors (bit-for-bit rollback) --------
    def model_state(self) -> dict:
        """The last result, whether it is stale, and :func:`capture_model_state` (the inputs and
        parameters are the front end's settable variables)."""
        return {"result": copy.deepcopy(self._result), "dirty": self._dirty, "failed_message": self._failed_message,
                "model": capture_model_state(self._model) if self._model is not None else None}

    def set_model_state(self, state: dict) -> None:
        if state["model"] is not None and self._model is not None:
            restore_model_state(self._model, state["model"])
        self._result = copy.deepcopy(state["result"])
        self._dirty = bool(state["dirty"])
        self._failed_message = state["failed_message"]

    @staticmethod
    def picklable_model_state(state: dict) -> dict:
        model_state = state.get("model")
        if model_state is not None:  # configurations hold SuperLU factors (not picklable): by key
            state["model"] = dict(model_state, configs=[(key, None) for key, _ in model_state["configs"]])
        return state


def capture_model_state(model) -> dict:
    """What evolves in a ``MechanicalModel`` between solves: the configurations (per nut position;
    shared, they are rebuilt identically), their warm-start vectors and the start values of their
    balls' Hertz ellipticity iteration, and the last preload state. Newton and the ellipticity
    iteration start from these, so restoring them makes the next solve bit for bit the same."""
    configs = list(model._configs.items())
    return {"configs": configs,
            "u_warm": [None if cfg.u_warm is None else cfg.u_warm.copy() for _, cfg in configs],
            "k_start": [copy.deepcopy(getattr(cfg.balls, "_k_start", None)) for _, cfg in configs],
            "last_state": copy.deepcopy(model._last_state)}


def restore_model_state(model, state: dict) -> None:
    """Restore :func:`capture_model_state` (the state stays usable for another restore).

    A deserialised state names its configurations by key only: those the instance still has are
    restored exactly; one it no longer has is rebuilt on demand (its preload equilibrium then starts
    from another vector, equal to Newton's force tolerance, not bit for bit)."""
    configs = {}
    for (key, cfg), u, k_start in zip(state["configs"], state["u_warm"], state["k_start"]):
        cfg = cfg if cfg is not None else model._configs.get(key)
        if cfg is None:
            continue
        cfg.u_warm = None if u is None else u.copy()
        cfg.balls._k_start = copy.deepcopy(k_start)
        configs[key] = cfg
    model._configs = configs
    model._last_state = copy.deepcopy(state["last_state"])
