"""The sections of a scenario file, one pydantic model each: operating cycle (thesis §3.1), thermal
model (Tables 4-7), friction (§5, §6.4), mapping (§6.3), coupling algorithm (§6.2), mechanics,
load cases, outputs, FMUs and the prediction band of the load cases.
"""
from __future__ import annotations

import math
from typing import Literal

from pydantic import AliasChoices, Field, field_validator, model_validator

from ballscrew_rig.validation import InputValueError, StrictModel
from ballscrew_rig.vocabulary import (FMI_VERSIONS, CouplingAlgorithmName, CouplingComponent, FmiVersion,
                                      FrictionModel, FrictionParameters, FrictionScaling, LoadJob, MappingMethod,
                                      ThermalParameterName, ThermalParameterSetName)

from .limits import MAX_DURATION_S, MAX_LOAD_CASES, MAX_LOAD_N, MIN_TIME_INCREMENT_S


class OperatingCycle(StrictModel):
    """Pendulum travel as the PLC sets it (thesis §3.1)."""

    travel_length_mm: float = Field(gt=0, allow_inf_nan=False, description="stroke length of the nuts [mm]")
    max_speed_rpm: float = Field(gt=0, le=10000, allow_inf_nan=False, description="maximum spindle speed [rpm]")
    acceleration_rpm_s: float = Field(
        default=3000.0, gt=0, allow_inf_nan=False,
        description="spindle acceleration and deceleration [rpm/s] (default: 500 rpm reached in 1/6 s)")
    dwell_s: float = Field(default=0.5, ge=0, le=MAX_DURATION_S, allow_inf_nan=False,
                           description="stand-still at each reversal [s]; at most the longest duration_s (1e308 "
                                       "overflowed the cycle period to inf and its phase to NaN)")
    start_position_mm: float | None = Field(
        default=None, allow_inf_nan=False,
        description="test-nut centre at t = 0 [mm from the motor-side spindle end]; default: start of the travel region")


class ThermalSettings(StrictModel):
    time_increment_s: float = Field(default=1.0, ge=MIN_TIME_INCREMENT_S, le=600, allow_inf_nan=False,
                                    description="internal time increment of the thermal model [s]")
    parameters: ThermalParameterSetName = Field(
        default="calibrated", description="parameter set of the rig file (thesis Tables 6, 7 or literature)")
    parameter_overrides: dict[ThermalParameterName, float] = Field(
        default_factory=dict, description="single parameters replacing those of the chosen set")
    constant_temperatures_degC: dict[CouplingComponent, float] | None = Field(
        default=None,
        description="replace the thermal model by constant component temperatures (thesis §6.2 Constant External Temperature)")

    @model_validator(mode="after")
    def _positive_overrides(self) -> ThermalSettings:
        for key, value in self.parameter_overrides.items():
            if not (math.isfinite(value) and value > 0):
                raise InputValueError(f"parameter_overrides.{key}", value, "a finite number > 0")
        for key, value in (self.constant_temperatures_degC or {}).items():
            if not (math.isfinite(value) and -50 <= value <= 200):
                raise InputValueError(f"constant_temperatures_degC.{key}", value, "-50 to 200 degC")
        return self


class FrictionSettings(StrictModel):
    source: FrictionModel = Field(
        default="stribeck_table", description="where the nut friction torque comes from (thesis §5, §6.4)")
    parameters: FrictionParameters = Field(
        default="literature", description="Tables 8/9 values or the thesis' adjusted ones (0.13; mu_0 0.1)")
    load_case: Literal["preload_only"] | float = Field(
        default="preload_only",
        description="whose contact state feeds the friction model: preload only (thesis §6.4) or an axial load [N]")

    @field_validator("load_case")
    @classmethod
    def _finite_load(cls, value: str | float) -> str | float:
        if not isinstance(value, str) and not (math.isfinite(value) and abs(value) <= MAX_LOAD_N):
            raise InputValueError("", value, f"'preload_only' or a finite axial load of at most {MAX_LOAD_N:g} N")
        return value
    scaling: FrictionScaling = Field(
        default="none",
        description="with source stribeck_table: the measured curve scaled by the load dependence of this friction "
                    "model (its torque at the current contact state over its torque at no external load and cold "
                    "preload), so the warm preload feeds back into the heat; none: the measured curve as it is")


class MappingSettings(StrictModel):
    method: MappingMethod = Field(
        default="weighted_mean_v2", description="thermal-to-mechanical mapping (thesis §6.3)")
    minimum_nodes: int = Field(default=30, ge=1, le=10000, description="minimum nodes parameter (thesis §6.3)")




class IterationSettings(StrictModel):
    """Convergence of one exchange interval of the ``iterative`` algorithm."""

    torque_tolerance_Nm: float = Field(default=1e-4, gt=0, allow_inf_nan=False,
                                       description="largest change of the exchanged nut friction torque curve between "
                                                   "iterations [N m]")
    temperature_tolerance_K: float = Field(default=1e-3, gt=0, allow_inf_nan=False,
                                           description="change of any coupling temperature between iterations [K]")
    max_iterations: int = Field(default=10, ge=2, le=1000,
                                description="iterations of one interval before the run fails (exit code 1)")


class AdaptiveSettings(StrictModel):
    """Step doubling of the ``adaptive`` algorithm (one step against two half steps)."""

    displacement_tolerance_um: float = Field(default=0.01, gt=0, allow_inf_nan=False,
                                             description="test-nut displacement (friction load case) [um]")
    preload_tolerance_N: float = Field(default=1.0, gt=0, allow_inf_nan=False, description="preload force [N]")
    temperature_tolerance_K: float = Field(default=0.01, gt=0, allow_inf_nan=False,
                                           description="any coupling temperature [K]")
    min_step_s: float | None = Field(default=None, gt=0, allow_inf_nan=False,
                                     description="smallest exchange step [s]; default: two thermal increments")
    max_step_s: float | None = Field(default=None, gt=0, allow_inf_nan=False,
                                     description="largest exchange step [s]; default: the duration")


class CouplingSettings(StrictModel):
    method: CouplingAlgorithmName = Field(
        default="nuh", validation_alias=AliasChoices("algorithm", "method"),
        description="the coupling algorithm (key 'algorithm' or, the older name, 'method'): nuh: one exchange; "
                    "uh: fixed exchange steps; iterative: fixed steps, each repeated to convergence; adaptive: "
                    "step doubling")
    exchange_steps: int | None = Field(default=None, ge=1, le=100000,
                                       description="number of exchanges (uh, iterative); adaptive: first step = "
                                                   "duration / exchange_steps (default 4)")
    iteration: IterationSettings = Field(default_factory=IterationSettings)
    adaptive: AdaptiveSettings = Field(default_factory=AdaptiveSettings)

    @model_validator(mode="before")
    @classmethod
    def _one_name(cls, data):
        if isinstance(data, dict) and "method" in data and "algorithm" in data:
            if data["method"] != data["algorithm"]:
                raise ValueError(f"method = {data['method']!r} and algorithm = {data['algorithm']!r} disagree; "
                                 "allowed: one of the two keys (method is the older name of algorithm)")
            data = {k: v for k, v in data.items() if k != "method"}  # one key named twice, not an unknown one
        return data

    @property
    def algorithm(self) -> str:
        return self.method

    @model_validator(mode="after")
    def _uh_needs_steps(self) -> CouplingSettings:
        if self.algorithm in ("uh", "iterative") and self.exchange_steps is None:
            raise ValueError(f"algorithm {self.algorithm!r} needs exchange_steps (an integer >= 1), e.g. "
                             "exchange_steps: 36")
        if self.algorithm == "nuh" and self.exchange_steps not in (None, 1):
            raise ValueError(f"algorithm 'nuh' has exactly one exchange; exchange_steps {self.exchange_steps} "
                             "is allowed only with algorithm 'uh', 'iterative' or 'adaptive'")
        ad = self.adaptive
        if ad.min_step_s is not None and ad.max_step_s is not None and ad.min_step_s > ad.max_step_s:
            raise InputValueError("adaptive.min_step_s", ad.min_step_s,
                                  f"at most adaptive.max_step_s = {ad.max_step_s:g}")
        return self


class MechanicsSettings(StrictModel):
    load_job: LoadJob = Field(default="static_implicit")
    load_steps: int = Field(default=5, ge=1, le=1000, description="partial load steps of the external load")
    preload_N: float | None = Field(default=None, gt=0, le=MAX_LOAD_N, allow_inf_nan=False,
                                    description="preload force [N]; default: the rig's; at most the largest axial "
                                                "load (1e300 made the contact solve overflow)")
    radial_thermal_expansion: bool = Field(
        default=True, description="radial thermal growth of nut bore and spindle in each ball's contact (false: "
                                  "the MTPlus assumption, axial expansion only)")
    ring_compliance: bool = Field(
        default=True, description="thick-ring (Lame) radial compliance of nut and spindle in series with each "
                                  "ball's Hertz contact (false: rigid rings, the MTPlus assumption)")


class LoadCases(StrictModel):
    axial_loads_N: list[float] = Field(
        default_factory=lambda: [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0],
        description="external axial loads on the test nut for the displacement test [N]")
    nut_position_m: float | None = Field(
        default=None, allow_inf_nan=False,
        description="test-nut centre [m from the motor-side spindle end] where both the cold and the warm load "
                    "cases are solved; default: where the nut stands, the cycle's start for the cold test (before "
                    "the run) and its position at the end of the run for the warm test")

    @model_validator(mode="after")
    def _finite(self) -> LoadCases:
        loads = self.axial_loads_N
        if not 1 <= len(loads) <= MAX_LOAD_CASES:
            raise InputValueError("axial_loads_N", f"{len(loads)} loads" if loads else loads,
                                  f"1 to {MAX_LOAD_CASES} axial loads (each costs a cold and a warm static solve of "
                                  "the mechanical model)")
        for i, f in enumerate(loads):
            if not (math.isfinite(f) and abs(f) <= MAX_LOAD_N):
                raise InputValueError(f"axial_loads_N[{i}]", f, f"finite loads of at most {MAX_LOAD_N:g} N")
        return self


class GifSettings(StrictModel):
    enabled: bool = False
    temperature_range_degC: tuple[float, float] | None = Field(
        default=None, description="colour range of the GIF [degC]; default: the range of the run")
    frame_interval_s: float = Field(default=300.0, gt=0, allow_inf_nan=False, description="time between frames [s]")

    @model_validator(mode="after")
    def _increasing_range(self) -> GifSettings:
        rng = self.temperature_range_degC
        if rng is not None and not (math.isfinite(rng[0]) and math.isfinite(rng[1]) and rng[0] < rng[1]):
            raise InputValueError("temperature_range_degC", list(rng),
                                  "two finite temperatures [low, high] with low < high (the colour scale)")
        return self


class OutputSettings(StrictModel):
    record_every_s: float = Field(default=10.0, gt=0, allow_inf_nan=False, description="timeseries.csv sampling [s]")
    plots: bool = True
    gif: GifSettings = Field(default_factory=GifSettings)


class FmuSettings(StrictModel):
    """The FMUs of the ``fmu`` backend."""

    fmi_version: FmiVersion = Field(
        default=2, description="FMI version of the two FMUs: 2 (FMI 2.0 co-simulation) or 3 (FMI 3.0 co-simulation "
                               "with Float64 arrays); the same numbers either way (ballscrew run --fmi-version "
                               "overrides it)")

    @field_validator("fmi_version", mode="before")
    @classmethod
    def _known_version(cls, value):
        if type(value) is not int or value not in FMI_VERSIONS:  # 2.0, true, '3': refused
            raise InputValueError("", value, " or ".join(map(str, FMI_VERSIONS)))
        return value


class UncertaintySettings(StrictModel):
    """The prediction band of the load cases (:mod:`ballscrew_cosim.calibration.mechanical.prediction_band`)."""

    calibration_result: str | None = Field(
        default=None, min_length=1,
        description="result.json of a mechanical calibration, relative to the scenario file: the load cases get a "
                    "+/- 2 sigma band (ballscrew run --calibration-result overrides it); default: no band")
    nut_temperature_sigma_K: float = Field(
        default=0.4, ge=0, le=50, allow_inf_nan=False,
        description="standard uncertainty of the warm nut temperatures [K]; default from thesis Fig. 31: the "
                    "calibrated thermal model's error on the test nut (T1, 500 rpm) is -1.30 % of about 28 degC")
    spindle_temperature_sigma_K: float = Field(
        default=1.0, ge=0, le=50, allow_inf_nan=False,
        description="standard uncertainty of the warm spindle temperatures [K]; default from thesis §3.2: the "
                    "spindle is measured only by a thermal camera of +/- 2 degC accuracy, read as 2 sigma")
    load_test_position_sigma_mm: float = Field(
        default=25.0, ge=0, le=1000, allow_inf_nan=False,
        description="standard uncertainty of where the nut stood during the load tests [mm]; default assumed: "
                    "the thesis does not say (test_rig.md), half a test-nut length")
