"""Calibration files: one YAML file says everything about one PSO calibration stage (thesis §4.4).

Validated like scenario files (pydantic, unknown key -> one message with the closest allowed key,
:class:`ballscrew_rig.UserInputError`, exit code 2). Units are in the keys. Paths (rig, logs) are
relative to the calibration file.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from ballscrew_rig import ThermalParameterSet, UserInputError
from ballscrew_rig.safe_yaml import check_input_path
from ballscrew_rig.units import RPM_TO_RAD_S
from ballscrew_rig.validation import StrictModel
from ballscrew_rig.vocabulary import (
    SensorName,
    Spacing,
    ThermalParameterName,
    ThermalParameterSetName,
)
from pydantic import Field, field_validator, model_validator

from ...scenario import InputFileWithRig, OperatingCycle, read_input_file
from . import pso

TIED_ALPHA_BEARINGS = "alpha_bearings_W_m2K"
"""One search dimension for alpha_bearingsSpindle = alpha_bearingsSupports (thesis §4.4 decision)."""
ParameterName = Literal[ThermalParameterName, "alpha_bearings_W_m2K"]
"""A search parameter: one of the thermal parameters, or the tied :data:`TIED_ALPHA_BEARINGS`."""


def targets(name: str) -> tuple[str, ...]:
    """ThermalParameterSet fields that one search parameter sets."""
    if name == TIED_ALPHA_BEARINGS:
        return ("alpha_bearings_spindle_W_m2K", "alpha_bearings_supports_W_m2K")
    return (name,)


class Bound(StrictModel):
    """Search range of one parameter."""

    lower: float = Field(gt=0, allow_inf_nan=False, description="smallest value (same unit as the parameter)")
    upper: float = Field(gt=0, allow_inf_nan=False, description="largest value")
    scale: Spacing = Field(
        default="linear", description="how the range maps onto the PSO's unit interval; log for ranges over decades")

    @model_validator(mode="after")
    def _ordered(self) -> Bound:
        if not self.lower < self.upper:
            raise ValueError(f"lower = {self.lower} is not below upper = {self.upper}; allowed: lower < upper")
        return self


class Experiment(StrictModel):
    """One measured test (one speed)."""

    name: str = Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.\-]+$")
    log: str = Field(min_length=1, description="measured CSV (time_s, T1..T18 [degC]), relative to this file")
    time_increment_s: float = Field(gt=0, le=600, allow_inf_nan=False, description="thermal model increment [s]")
    duration_s: float | None = Field(default=None, gt=0, allow_inf_nan=False,
                                     description="compared time [s]; default: the whole log")
    compare_every_s: float | None = Field(
        default=None, gt=0, allow_inf_nan=False,
        description="spacing of the instants compared in Eq. 50 [s], a multiple of time_increment_s; default: every step")
    operating_cycle: OperatingCycle
    nut_friction_torque_Nm: float | None = Field(
        default=None, gt=0, allow_inf_nan=False,
        description="constant nut friction torque [N m]; default: the rig's Stribeck table M(|omega|) (§4.4)")


class FilterSettings(StrictModel):
    kind: Literal["none", "butterworth"] = Field(
        default="none", description="butterworth: zero-phase (forward-backward) Butterworth low-pass")
    order: int = Field(default=2, ge=1, le=8, description="order of one pass")
    cutoff_period_s: float = Field(default=120.0, gt=0, allow_inf_nan=False, description="1 / cutoff frequency [s]")


class PostProcessing(StrictModel):
    offset_window_s: float = Field(
        default=0.0, ge=0, le=3600, allow_inf_nan=False,
        description="'at the start' of §3.2 = mean over the first offset_window_s seconds (0: first sample)")
    filter: FilterSettings = Field(default_factory=FilterSettings)


class PsoSettings(StrictModel):
    seed: int = Field(default=0, ge=0, le=2 ** 63 - 1)
    iterations: int = Field(default=100, ge=1, le=pso.MAX_ITERATIONS, description="swarm evaluations (thesis: 100)")
    swarm_size: int | None = Field(default=None, ge=2, le=10000, description="default: Eq. 51")
    inertia: float = Field(default=pso.DEFAULT_INERTIA, ge=0, lt=1)
    cognitive: float = Field(default=pso.DEFAULT_COGNITIVE, ge=0, le=4)
    social: float = Field(default=pso.DEFAULT_SOCIAL, ge=0, le=4)
    max_velocity: float = Field(default=pso.DEFAULT_MAX_VELOCITY, gt=0, le=1,
                                description="largest step per iteration, as a fraction of each range")
    refresh_after: int | None = Field(default=pso.DEFAULT_REFRESH_AFTER, ge=1, le=100000,
                                      description="iterations without personal improvement before a refresh; null: never")


class DaskSettings(StrictModel):
    executor: Literal["dask", "serial"] = Field(default="dask", description="serial: in this process, for debugging")
    scheduler: str | None = Field(default=None, description="address of a running scheduler; default: a LocalCluster")
    workers: int | None = Field(default=None, ge=1, le=1024, description="LocalCluster workers; default: one per core")
    retries: int = Field(default=3, ge=0, le=100, description="retries of a failed task")


class CalibrationFile(InputFileWithRig):
    """One calibration stage."""

    name: str = Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    rig: str = Field(min_length=1, description="a shipped rig by name (wzl_test_rig) or a rig file, relative to this file")
    model: str = Field(
        default="thermal", description="thermal: ballscrew_thermal.ThermalModel; or the import path "
        "'package.module:Class' of another model with its interface")
    base_parameters: ThermalParameterSetName = Field(
        default="literature", description="rig parameter set for everything not calibrated here")
    fixed_parameters: dict[ThermalParameterName, float] = Field(
        default_factory=dict, description="values replacing the base set (e.g. results of an earlier stage)")
    start: ThermalParameterSetName = Field(
        default="literature", description="parameter set whose values seed particle 0 and the 'literature' table")
    parameters: dict[ParameterName, Bound] = Field(description="the search space")
    sensors: list[SensorName] = Field(min_length=1, description="sensors in the cost (Eq. 49)")
    experiments: list[Experiment] = Field(min_length=1, description="one per speed; the cost sums over them")
    post_processing: PostProcessing = Field(default_factory=PostProcessing)
    pso: PsoSettings = Field(default_factory=PsoSettings)
    dask: DaskSettings = Field(default_factory=DaskSettings)
    output_dir: str | None = Field(default=None, description="default: results/<name> (relative to the working directory)")

    @field_validator("model")
    @classmethod
    def _known_model(cls, value: str) -> str:
        from .models import MODELS, model_class

        if value not in MODELS:
            model_class(value)  # its ValueError names the value and what is allowed
        return value

    @model_validator(mode="after")
    def _consistent(self) -> CalibrationFile:
        if not self.parameters:
            raise ValueError("allowed: at least one parameter to calibrate")
        if TIED_ALPHA_BEARINGS in self.parameters and (
                {"alpha_bearings_spindle_W_m2K", "alpha_bearings_supports_W_m2K"} & set(self.parameters)):
            raise ValueError(f"{TIED_ALPHA_BEARINGS} sets both alpha_bearings_spindle_W_m2K and "
                             "alpha_bearings_supports_W_m2K; allowed: either it or those two")
        if len(set(self.sensors)) != len(self.sensors):
            raise ValueError(f"sensors {self.sensors} repeat a sensor; allowed: each sensor once")
        if {"T11", "T12"} & set(self.sensors):
            raise ValueError("sensors T11 and T12 define the ambient (§3.2) and are constant after post-processing; "
                             "allowed: any of T1..T10, T13..T18")
        names = [e.name for e in self.experiments]
        if len(set(names)) != len(names):
            raise ValueError(f"experiment names {names} repeat; allowed: unique names")
        for key, value in self.fixed_parameters.items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"fixed_parameters.{key} = {value!r}; allowed: a finite number > 0")
        fixed_targets = set(self.fixed_parameters)
        for name in self.parameters:
            clash = fixed_targets & set(targets(name))
            if clash:
                raise ValueError(f"parameter '{name}' is both calibrated and in fixed_parameters ({sorted(clash)}); "
                                 "allowed: one of the two")
        return self

    # -- resolved objects ---------------------------------------------------------------------------
    def log_path(self, experiment: Experiment) -> Path:
        return (self._base_dir / experiment.log).resolve()

    @property
    def names(self) -> list[str]:
        """Search parameters in file order (the PSO dimensions)."""
        return list(self.parameters)

    def base_set(self) -> ThermalParameterSet:
        base = getattr(self.rig_data.thermal_parameters, self.base_parameters)
        return base.model_copy(update=dict(self.fixed_parameters))

    def start_values(self) -> np.ndarray:
        """Values of the ``start`` set for the search parameters."""
        start = getattr(self.rig_data.thermal_parameters, self.start)
        return np.array([getattr(start, targets(n)[0]) for n in self.names])

    def full_parameters(self, values: np.ndarray) -> dict[str, float]:
        """A full ThermalParameterSet (as a dict) from search values."""
        out = self.base_set().model_dump()
        for name, value in zip(self.names, values):
            for field in targets(name):
                out[field] = float(value)
        return out

    def friction_torque_Nm(self, experiment: Experiment):
        """Nut friction torque: a given constant [N m], or the rig's measured Stribeck table as a
        function of |omega| (thesis §4.4: "use the experimental friction data from the test rig")."""
        from .models import StribeckTorque

        if experiment.nut_friction_torque_Nm is not None:
            return experiment.nut_friction_torque_Nm
        return StribeckTorque.from_rig(self.rig_data)

    def output_path(self) -> Path:
        return Path(self.output_dir) if self.output_dir else Path("results") / self.name


def load_calibration(path: Path | str, check_logs: bool = True) -> CalibrationFile:
    """Read and validate a calibration file; rig, logs (unless ``check_logs`` is False) and bounds are
    cross-checked.

    Raises
    ------
    UserInputError
        Any mistake, with one message naming the key, the value and what is allowed.
    """
    path = Path(path)
    cal = read_input_file(CalibrationFile, path, "calibration")
    for i, e in enumerate(cal.experiments):
        if check_logs:
            check_input_path(cal.log_path(e), f"calibration '{path}': key 'experiments[{i}].log' = '{e.log}': log",
                             "a CSV log relative to the calibration file")
        if e.compare_every_s is not None:
            ratio = e.compare_every_s / e.time_increment_s
            if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                raise UserInputError(f"calibration '{path}': key 'experiments[{i}].compare_every_s' = "
                                     f"{e.compare_every_s} is not a multiple of time_increment_s = "
                                     f"{e.time_increment_s}; allowed: k * time_increment_s, k = 1, 2, ...")
        if e.duration_s is not None and e.time_increment_s > e.duration_s:
            raise UserInputError(f"calibration '{path}': key 'experiments[{i}].time_increment_s' = "
                                 f"{e.time_increment_s} exceeds duration_s = {e.duration_s}; allowed: <= duration_s")
    start = cal.start_values()
    for name, value in zip(cal.names, start):
        b = cal.parameters[name]
        if not b.lower <= value <= b.upper:
            raise UserInputError(f"calibration '{path}': key 'parameters.{name}' spans {b.lower}..{b.upper}, but the "
                                 f"'{cal.start}' start value is {value}; allowed: bounds that contain the start value")
    lo, hi = cal.rig_data.nut_center_range_m()
    for i, e in enumerate(cal.experiments):
        oc = e.operating_cycle
        s = lo if oc.start_position_mm is None else oc.start_position_mm / 1000.0
        if s < lo - 1e-12 or s + oc.travel_length_mm / 1000.0 > hi + 1e-12:
            raise UserInputError(f"calibration '{path}': key 'experiments[{i}].operating_cycle' moves the test nut "
                                 f"from {s * 1000:.1f} to {(s + oc.travel_length_mm / 1000) * 1000:.1f} mm; "
                                 f"allowed: within {lo * 1000:.1f} to {hi * 1000:.1f} mm")
    return cal


def cycle_of(cal: CalibrationFile, experiment: Experiment):
    """The pendulum cycle of an experiment in SI units."""
    from ballscrew_rig import PendulumCycle
    rig = cal.rig_data
    oc = experiment.operating_cycle
    lo, _ = rig.nut_center_range_m()
    start = lo if oc.start_position_mm is None else oc.start_position_mm / 1000.0
    return PendulumCycle(travel_length_m=oc.travel_length_mm / 1000.0, max_speed_rad_s=oc.max_speed_rpm * RPM_TO_RAD_S,
                         acceleration_rad_s2=oc.acceleration_rpm_s * RPM_TO_RAD_S, dwell_s=oc.dwell_s,
                         start_position_m=start, lead_m=rig.spindle.thread.lead_m)
