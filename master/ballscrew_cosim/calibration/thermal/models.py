"""What one calibration task runs: a thermal model for one parameter set and one experiment.

``model: thermal`` (the default) is ``ballscrew_thermal.ThermalModel`` (docs/interfaces.md). Any
other model with its interface (``model(rig, params, time_increment_s=, initial_temperature_K=)``
and ``.simulate(cycle, duration_s, nut_friction_torque_Nm, ambient_temperature_K, record_every_s)``)
is named by its import path, ``package.module:Class`` (the tests use a cheap lumped stand-in this
way); each worker imports it by that name.

The thermal model is evaluated by one ``ThermalModel.simulate`` over the experiment: the same
discretisation of the operating cycle as ``ballscrew run`` (which steps the same call chunk by chunk)
and the thermal FMU's internal-cycle mode, with the nut friction torque the experiment names (the
rig's measured Stribeck curve as a :class:`~ballscrew_rig.friction_curve.FrictionCurve`, or a
constant). :func:`scenario_case` makes the thermal side of a scenario such an experiment.

Tasks are pure functions of (experiment, parameters, measured target): the same input gives
bit-identical output on any worker. A per-process cache keeps the parsed rig, so a task does only
the simulation.
"""
from __future__ import annotations

import importlib
import math
import re
from dataclasses import dataclass

import numpy as np
from ballscrew_rig import (
    PendulumCycle,
    Rig,
    ThermalParameterSet,
    UserInputError,
    load_rig,
)
from ballscrew_rig.friction_curve import FrictionCurve
from ballscrew_rig.units import KELVIN_OFFSET_K
from ballscrew_rig.vocabulary import SENSOR_NAMES
from scipy import linalg

from .indices import mspe

MODELS = {"thermal": "ballscrew_thermal:ThermalModel"}
"""Model names a calibration file may use -> import path; any other ``package.module:Class`` works too."""
MODEL_PATH = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


@dataclass(frozen=True)
class ExperimentCase:
    """One speed of a calibration: everything a worker needs to simulate it (picklable, small).

    Attributes
    ----------
    name
        Experiment name (e.g. ``500rpm``).
    model
        A key of :data:`MODELS` or an import path ``package.module:Class``.
    rig_path
        Rig file (absolute).
    cycle
        The pendulum travel (SI).
    time_increment_s
        Thermal time increment [s] (thesis: 10 s bearings; 6 s at 500 rpm, 4 s at 1000 rpm nuts).
    duration_s
        Simulated time [s].
    nut_friction_torque_Nm
        Nut friction torque fed to the model: a constant [N m] or a :class:`StribeckTorque`.
    ambient_K
        Ambient [K] (§3.2: mean of T11, T12 at the start).
    sensors
        Sensors compared.
    compare_every_s
        Spacing of the compared instants [s], a multiple of the increment (every step: Eq. 50 as
        printed; a coarser spacing lets the model step in blocks between records).
    initial_K
        Uniform temperature of all bodies at t = 0 [K]; None: the ambient (a measured experiment).
    rig_overlay_path
        Rig overlay file (absolute) applied to ``rig_path``, or None.
    """

    name: str
    model: str
    rig_path: str
    cycle: PendulumCycle
    time_increment_s: float
    duration_s: float
    nut_friction_torque_Nm: "float | StribeckTorque"
    ambient_K: float
    sensors: tuple[str, ...]
    compare_every_s: float | None = None
    initial_K: float | None = None
    rig_overlay_path: str | None = None

    @property
    def record_every_s(self) -> float:
        return self.time_increment_s if self.compare_every_s is None else self.compare_every_s

    @property
    def initial_temperature_K(self) -> float:
        return self.ambient_K if self.initial_K is None else self.initial_K


    @property
    def times_s(self) -> np.ndarray:
        """Instants compared, t_i = i * record_every_s, i = 1..n (Eq. 50; t = 0 carries no information
        after the §3.2 offset removal) [s]."""
        n = int(math.floor(self.duration_s / self.record_every_s + 1e-9))
        return self.record_every_s * np.arange(1, n + 1)


@dataclass(frozen=True)
class StribeckTorque:
    """Nut friction torque from the rig's measured Stribeck table: the friction curve
    ``FrictionCurve.measured(rig)`` (the table at the rig's curve speeds, exactly the table), held
    as plain tuples so that a task's inputs hash the same on every worker.

    Attributes
    ----------
    speeds_rad_s, torques_Nm
        The curve's points (speeds increasing); linear between them, constant beyond the last.
    """

    speeds_rad_s: tuple[float, ...]
    torques_Nm: tuple[float, ...]

    @classmethod
    def from_rig(cls, rig: Rig) -> "StribeckTorque":
        curve = FrictionCurve.measured(rig)
        return cls(tuple(float(v) for v in curve.speeds_rad_s), tuple(float(v) for v in curve.torques_Nm))

    def curve(self) -> FrictionCurve:
        """The curve as ``ThermalModel.simulate`` takes it (exact quadrature between its speeds)."""
        return FrictionCurve(np.array(self.speeds_rad_s), np.array(self.torques_Nm))


def simulated_torque(nut_friction_torque_Nm: "float | StribeckTorque") -> "float | FrictionCurve":
    """What a model's ``simulate`` is fed for an experiment's torque: the constant [N m], or the
    measured curve as a FrictionCurve (a function of |omega| too, for other models)."""
    if isinstance(nut_friction_torque_Nm, StribeckTorque):
        return nut_friction_torque_Nm.curve()
    return float(nut_friction_torque_Nm)


_RIGS: dict[tuple[str, str | None], Rig] = {}


def cached_rig(path: str, overlay: str | None = None) -> Rig:
    """The rig of ``path`` (with the rig overlay file ``overlay``), parsed once per process (worker
    cache)."""
    rig = _RIGS.get((path, overlay))
    if rig is None:
        rig = _RIGS[(path, overlay)] = load_rig(path, overlay=overlay)
    return rig


def scenario_case(scenario, model: str = "thermal", sensors: tuple[str, ...] = SENSOR_NAMES) -> ExperimentCase:
    """The thermal side of ``ballscrew run`` of ``scenario`` as a calibration experiment: its rig
    (and overlay), cycle, increment, duration, ambient, initial temperature and friction source,
    compared at the scenario's ``outputs.record_every_s``. Simulate it with
    :func:`simulate_case` and ``scenario.thermal_parameters().model_dump()``.

    Raises
    ------
    UserInputError
        A scenario whose thermal side needs the mechanics (friction fed back: ``friction.source``
        not ``stribeck_table`` or ``friction.scaling`` not ``none``) or has no thermal model
        (``thermal.constant_temperatures_degC``).
    """
    friction = scenario.friction
    if friction.source != "stribeck_table" or friction.scaling != "none":
        key, value = ("friction.source", friction.source) if friction.source != "stribeck_table" else \
            ("friction.scaling", friction.scaling)
        raise UserInputError(f"scenario '{key}' = {value!r}: the heat then depends on the mechanics, which a "
                             "calibration does not run; allowed: friction.source stribeck_table with "
                             "friction.scaling none (the measured curve)")
    if scenario.thermal.constant_temperatures_degC is not None:
        raise UserInputError(f"scenario 'thermal.constant_temperatures_degC' = "
                             f"{scenario.thermal.constant_temperatures_degC!r}: no thermal model to evaluate; allowed: "
                             "unset")
    overlay = scenario.rig_overlay_path
    return ExperimentCase(
        name=scenario.name, model=model, rig_path=str(scenario.rig_path), cycle=scenario.cycle(),
        time_increment_s=float(scenario.thermal.time_increment_s), duration_s=float(scenario.duration_s),
        nut_friction_torque_Nm=StribeckTorque.from_rig(scenario.rig_data), ambient_K=float(scenario.ambient_K),
        sensors=tuple(sensors), compare_every_s=float(scenario.outputs.record_every_s),
        initial_K=float(scenario.initial_temperature_K), rig_overlay_path=None if overlay is None else str(overlay))


def model_class(name: str) -> type:
    """The model class of ``name``: a key of :data:`MODELS` or an import path ``package.module:Class``.

    Raises
    ------
    ValueError
        Not such a name, or nothing importable by it.
    """
    path = MODELS.get(name, name)
    if not MODEL_PATH.match(path):
        raise ValueError(f"model {name!r}; allowed: {', '.join(MODELS)} or an import path 'package.module:Class'")
    module, _, attr = path.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"model {name!r} cannot be imported ({exc}); allowed: {', '.join(MODELS)} or an "
                         "importable 'package.module:Class'") from None


def make_model(name: str, rig: Rig, params: ThermalParameterSet, time_increment_s: float,
               initial_temperature_K: float):
    """Construct the model ``name`` (see :func:`model_class`) for one parameter set."""
    return model_class(name)(rig, params, time_increment_s=time_increment_s,
                             initial_temperature_K=initial_temperature_K)


def simulate_case(case: ExperimentCase, params: dict[str, float]) -> np.ndarray:
    """Sensor temperatures of one experiment at :attr:`ExperimentCase.times_s`.

    Parameters
    ----------
    case
        The experiment.
    params
        A full ThermalParameterSet as a dict (SI, W/m^2K for the alphas).

    Returns
    -------
    numpy.ndarray
        Shape (steps, sensors) [degC]; NaN if the model failed.
    """
    rig = cached_rig(case.rig_path, case.rig_overlay_path)
    model = make_model(case.model, rig, ThermalParameterSet(**params), case.time_increment_s,
                       case.initial_temperature_K)
    frame = model.simulate(case.cycle, case.duration_s, simulated_torque(case.nut_friction_torque_Nm), case.ambient_K,
                           case.record_every_s)
    t = frame["time_s"].to_numpy(dtype=float)
    times = case.times_s
    out = np.empty((len(times), len(case.sensors)))
    for j, s in enumerate(case.sensors):
        out[:, j] = np.interp(times, t, frame[s].to_numpy(dtype=float)) - KELVIN_OFFSET_K
    return out


def evaluate_case(case: ExperimentCase, params: dict[str, float], measured_degC: np.ndarray) -> np.ndarray:
    """One calibration task: per-sensor MSPE (thesis Eq. 50) of one parameter set on one experiment.

    A parameter set the model refuses (``UserInputError`` from the model, e.g. a contact
    conductance that the chosen increment cannot integrate stably) or that makes it fail is
    infeasible: its cost is +inf and the swarm moves on. (If a whole iteration is infeasible the
    driver re-raises the model's message.)

    Returns
    -------
    numpy.ndarray
        Shape (sensors,); +inf where the simulation failed, diverged or was refused.
    """
    try:
        sim = simulate_case(case, params)
    except (FloatingPointError, ArithmeticError, linalg.LinAlgError, UserInputError):
        return np.full(len(case.sensors), np.inf)
    values = mspe(measured_degC, sim)
    return np.where(np.isfinite(values), values, np.inf)


def evaluate_particle(cases: list[ExperimentCase], params: dict[str, float],
                      measured_degC: list[np.ndarray]) -> list[np.ndarray]:
    """One Dask task: :func:`evaluate_case` of one parameter set on every experiment, in order (the
    per-sensor MSPE of each, see there)."""
    return [evaluate_case(c, params, t) for c, t in zip(cases, measured_degC)]
