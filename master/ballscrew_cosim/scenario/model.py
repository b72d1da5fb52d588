"""Scenario files: one YAML file says everything about a run (DESIGN.md, "Scenario YAML").

Parsed once into frozen pydantic objects; units are in the keys (``speed_rpm``, ``duration_s``,
``ambient_degC``) and converted to SI only through the properties of these objects. Every user
mistake raises :class:`ballscrew_rig.UserInputError` with one message naming the key, the value
and what is allowed.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Literal, TypeVar

from pydantic import AliasChoices, Field, PrivateAttr, field_validator, model_validator

from ballscrew_rig import PendulumCycle, Rig, UserInputError, load_rig, load_yaml_mapping
from ballscrew_rig.paths import resolve_rig_reference, shipped_rigs
from ballscrew_rig.rig import ThermalParameterSet
from ballscrew_rig.units import KELVIN_OFFSET_K, RPM_TO_RAD_S
from ballscrew_rig.safe_yaml import check_input_path
from ballscrew_rig.validation import InputValueError, StrictModel, validate_or_raise
from ballscrew_rig.vocabulary import (FMI_VERSIONS, FmiVersion, FrictionModel, FrictionParameters, FrictionScaling,
                                      LoadJob, MappingMethod)

from ballscrew_thermal.air import TABLE_T_MAX_K, TABLE_T_MIN_K

InputFile = TypeVar("InputFile", bound="InputFileWithRig")

Finite = Field(allow_inf_nan=False)

# Bounds that `run` would otherwise find only after the models start (issue 13: validate runs every check).
THERMAL_MODEL_MAX_K = 400.0
"""Highest initial temperature the thermal model accepts [K] (``ballscrew_thermal.inputs.check_settings``)."""
MIN_TEMPERATURE_DEGC = float(math.ceil(TABLE_T_MIN_K - KELVIN_OFFSET_K))
"""Lowest ambient and initial temperature [degC]: the air property table of the convection
correlations starts at 230 K (-43.15 degC); with air and bodies above it every film temperature
(their mean) is inside the table. Rounded up to -43 degC: at exactly 230 K the film temperature
undershoots the table by rounding (-43.15 + 273.15 = 229.99999999999997)."""
MAX_INITIAL_TEMPERATURE_DEGC = round(min(TABLE_T_MAX_K, THERMAL_MODEL_MAX_K) - KELVIN_OFFSET_K, 9)
"""Highest initial body temperature [degC] (the thermal model's bound, inside the air table)."""
MIN_TIME_INCREMENT_S = 1e-6
"""Smallest thermal increment the thermal model accepts [s] (``ballscrew_thermal.inputs.check_settings``)."""
MAX_THERMAL_INCREMENTS = 10_000_000
"""Most thermal increments of a run: each is one implicit solve (about 0.3 ms for the shipped mesh,
so 1e7 are about an hour of wall time)."""
MAX_DURATION_S = 30 * 86400
"""Longest simulated time of a run, and longest dwell at a reversal [s] (30 days)."""
MAX_RECORDS = 1_000_000
"""Most rows of timeseries.csv (about 60 columns, 0.5 KB a row in memory: 500 MB)."""
MAX_GIF_FRAMES = 1000
"""Most frames of the temperature GIF (about 2.4 MB each while it is written)."""
MAX_LOAD_CASES = 1000
"""Most axial loads: each costs a cold and a warm static solve (100000 ran about 50 min)."""
MAX_LOAD_N = 1e6
"""Largest axial load in magnitude [N] (20 x the 50 kN the drive is rated for)."""
SCENARIO_NAME_ALLOWED = ("letters, digits, '_', '-' and '.', starting with a letter, digit or '_' (the name is the "
                         "folder results/<name>; '.' and '..' would write into another folder)")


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
    parameters: Literal["calibrated", "literature"] = Field(
        default="calibrated", description="parameter set of the rig file (thesis Tables 6, 7 or literature)")
    parameter_overrides: dict[
        Literal["fix_bearing_factor", "loose_bearing_factor", "nut_screw_factor", "internal_conduction",
                "alpha_bearings_spindle_W_m2K", "alpha_bearings_supports_W_m2K", "alpha_sink_W_m2K",
                "alpha_nut_screw_W_m2K", "alpha_nut_counternut_W_m2K", "alpha_nut_socket_W_m2K",
                "alpha_socket_support_W_m2K"],
        float] = Field(default_factory=dict, description="single parameters replacing those of the chosen set")
    constant_temperatures_degC: dict[Literal["spindle", "nut", "counternut"], float] | None = Field(
        default=None,
        description="replace the thermal model by constant component temperatures (thesis §6.2 Constant External Temperature)")

    @model_validator(mode="after")
    def _positive_overrides(self) -> "ThermalSettings":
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


CouplingAlgorithmName = Literal["nuh", "uh", "iterative", "adaptive"]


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
    def _uh_needs_steps(self) -> "CouplingSettings":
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
    def _finite(self) -> "LoadCases":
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
    def _increasing_range(self) -> "GifSettings":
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
    """The FMUs of the ``fmu`` backend (issue 14)."""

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
    """The prediction band of the load cases (:mod:`ballscrew_cosim.uncertainty`)."""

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


class InputFileWithRig(StrictModel):
    """Base of input files with a ``rig`` key (scenario, calibration): paths resolve against the
    file's folder, the rig is loaded once on first use. Subclasses declare the ``rig`` field."""

    _base_dir: Path = PrivateAttr(default=Path("."))
    _rig: Rig | None = PrivateAttr(default=None)

    @property
    def base_dir(self) -> Path:
        return self._base_dir

    @property
    def rig_path(self) -> Path:
        return resolve_rig_reference(self.rig, self._base_dir)

    @property
    def rig_overlay_path(self) -> Path | None:
        """The rig overlay file (``rig_overlay`` key; scenarios only), resolved, or None."""
        overlay = getattr(self, "rig_overlay", None)
        # absolute, not resolve(): resolving a symlink loop raised RuntimeError before the file check
        return Path(os.path.abspath(self._base_dir / overlay)) if overlay else None

    @property
    def rig_data(self) -> Rig:
        if self._rig is None:
            self._rig = load_rig(self.rig_path, overlay=self.rig_overlay_path)
        return self._rig


class Scenario(InputFileWithRig):
    """One run of the co-simulation."""

    name: str = Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$")
    description: str = ""
    rig: str = Field(min_length=1, description="a shipped rig by name (wzl_test_rig) or a rig file, relative to the scenario file")
    rig_overlay: str | None = Field(
        default=None, min_length=1,
        description="rig overlay file whose values replace the rig's (e.g. rig_overlay.yaml written by a "
                    "mechanical calibration), relative to the scenario file")
    duration_s: float = Field(gt=0, le=MAX_DURATION_S, allow_inf_nan=False, description="simulated time [s]")
    ambient_degC: float = Field(
        default=20.0, ge=MIN_TEMPERATURE_DEGC, le=100, allow_inf_nan=False,
        description="air and ground [degC]; from -43 degC: the air property table starts at 230 K")
    initial_temperature_degC: float | None = Field(
        default=None, ge=MIN_TEMPERATURE_DEGC, le=MAX_INITIAL_TEMPERATURE_DEGC, allow_inf_nan=False,
        description="all bodies at t = 0 [degC]; default: ambient; from -43 degC (the air table starts at 230 K) "
                    "to 126.85 degC (the thermal model accepts up to 400 K)")
    operating_cycle: OperatingCycle
    thermal: ThermalSettings = Field(default_factory=ThermalSettings)
    friction: FrictionSettings = Field(default_factory=FrictionSettings)
    mapping: MappingSettings = Field(default_factory=MappingSettings)
    coupling: CouplingSettings = Field(default_factory=CouplingSettings)
    mechanics: MechanicsSettings = Field(default_factory=MechanicsSettings)
    load_cases: LoadCases = Field(default_factory=LoadCases)
    outputs: OutputSettings = Field(default_factory=OutputSettings)
    fmu: FmuSettings = Field(default_factory=FmuSettings)
    uncertainty: UncertaintySettings = Field(default_factory=UncertaintySettings)

    @property
    def calibration_result_path(self) -> Path | None:
        """``uncertainty.calibration_result`` resolved against the scenario file, or None."""
        value = self.uncertainty.calibration_result
        return (self._base_dir / value).resolve() if value else None

    @field_validator("name", mode="before")
    @classmethod
    def _folder_name(cls, value):
        if isinstance(value, str) and value and not (value[0].isascii() and (value[0].isalnum() or value[0] == "_")):
            raise InputValueError("", value, SCENARIO_NAME_ALLOWED)
        return value

    @model_validator(mode="after")
    def _time_grid(self) -> "Scenario":
        duration, dt = self.duration_s, self.thermal.time_increment_s
        if dt > duration:
            raise InputValueError("thermal.time_increment_s", dt, f"at most duration_s = {duration:g}")
        if duration / dt > MAX_THERMAL_INCREMENTS:
            raise InputValueError("thermal.time_increment_s", dt,
                                  f"at least duration_s / {MAX_THERMAL_INCREMENTS} = {duration / MAX_THERMAL_INCREMENTS:g} "
                                  "s (each increment is one implicit solve of the thermal model)")
        if self.coupling.algorithm != "nuh":
            n = self.exchange_steps
            if duration / n < dt:
                raise InputValueError("coupling.exchange_steps", n,
                                      f"at most duration_s / thermal.time_increment_s = {int(duration // dt)} (each "
                                      "exchange step at least one thermal increment long)")
        min_step = self.coupling.adaptive.min_step_s
        if self.coupling.algorithm == "adaptive" and min_step is not None and min_step < dt:
            raise InputValueError("coupling.adaptive.min_step_s", min_step,
                                  f"at least thermal.time_increment_s = {dt:g} s (a step is whole thermal increments)")
        every = self.outputs.record_every_s
        if every < dt or duration / every > MAX_RECORDS:
            default = "" if "record_every_s" in self.outputs.model_fields_set else " (the default)"
            raise InputValueError("outputs.record_every_s", every,
                                  f"at least thermal.time_increment_s = {dt:g} s (rows are taken at the ends of "
                                  f"thermal increments) and at least duration_s / {MAX_RECORDS} = "
                                  f"{duration / MAX_RECORDS:g} s (at most {MAX_RECORDS} rows){default}")
        gif = self.outputs.gif
        if gif.enabled and (gif.frame_interval_s < dt or duration / gif.frame_interval_s > MAX_GIF_FRAMES):
            raise InputValueError("outputs.gif.frame_interval_s", gif.frame_interval_s,
                                  f"at least thermal.time_increment_s = {dt:g} s and at least duration_s / "
                                  f"{MAX_GIF_FRAMES} = {duration / MAX_GIF_FRAMES:g} s (at most {MAX_GIF_FRAMES} "
                                  "frames of about 2.4 MB each)")
        return self

    # -- resolved objects ------------------------------------------------------------------------
    @property
    def ambient_K(self) -> float:
        return self.ambient_degC + KELVIN_OFFSET_K

    @property
    def initial_temperature_K(self) -> float:
        t = self.ambient_degC if self.initial_temperature_degC is None else self.initial_temperature_degC
        return t + KELVIN_OFFSET_K

    @property
    def load_case_nut_positions_m(self) -> tuple[float, float]:
        """Where the cold and the warm load cases are solved [m]: ``load_cases.nut_position_m`` for
        both, else where a rig is load-tested, where the nut stands: the cold test before the run
        at the cycle's start, the warm test right after it where the cycle ends."""
        if self.load_cases.nut_position_m is not None:
            z = float(self.load_cases.nut_position_m)
            return z, z
        cycle = self.cycle()
        return cycle.nut_position(0.0), cycle.nut_position(float(self.duration_s))

    @property
    def exchange_steps(self) -> int:
        if self.coupling.algorithm == "nuh":
            return 1
        return int(self.coupling.exchange_steps or (4 if self.coupling.algorithm == "adaptive" else 1))

    _where: str = PrivateAttr(default="scenario")
    """How error messages name this scenario (``scenario '<file>'``; :meth:`from_file` sets it)."""

    @classmethod
    def from_file(cls, path: Path | str) -> "Scenario":
        """:func:`load_scenario`; :meth:`with_changes` then names the file in its errors, as the CLI does."""
        scenario = load_scenario(path)
        scenario._where = f"scenario '{path}'"
        return scenario

    @classmethod
    def from_dict(cls, data: dict, base_dir: Path | str = ".") -> "Scenario":
        """A scenario from the mapping a scenario file holds, validated as the file is; relative paths
        (``rig``, ``rig_overlay``, ``uncertainty.calibration_result``) resolve against ``base_dir``."""
        from .api import scenario_from_dict

        return scenario_from_dict(data, base_dir=base_dir)

    def with_changes(self, **changes: object) -> "Scenario":
        """This scenario with keys changed, validated as the file is (:func:`ballscrew_cosim.api.with_changes`:
        ``duration_s=600``, ``**{"operating_cycle.max_speed_rpm": 1000}``)."""
        from .api import with_changes

        return with_changes(self, changes)

    def with_fmi_version(self, version: int) -> "Scenario":
        """This scenario with ``fmu.fmi_version`` replaced (``ballscrew run --fmi-version``; same folder and rig)."""
        return self.model_copy(update={"fmu": FmuSettings(fmi_version=version)})

    def thermal_parameters(self) -> ThermalParameterSet:
        base = getattr(self.rig_data.thermal_parameters, self.thermal.parameters)
        return base.model_copy(update=dict(self.thermal.parameter_overrides))

    def cycle(self) -> PendulumCycle:
        """The operating cycle in SI units."""
        rig = self.rig_data
        oc = self.operating_cycle
        start = rig.parking_position_m() if oc.start_position_mm is None else oc.start_position_mm / 1000.0
        return PendulumCycle(
            travel_length_m=oc.travel_length_mm / 1000.0,
            max_speed_rad_s=oc.max_speed_rpm * RPM_TO_RAD_S,
            acceleration_rad_s2=oc.acceleration_rpm_s * RPM_TO_RAD_S,
            dwell_s=oc.dwell_s,
            start_position_m=start,
            lead_m=rig.spindle.thread.lead_m,
        )

    def resolved_dict(self) -> dict:
        """Every key with its default filled in (for scenario.resolved.yaml)."""
        data = self.model_dump(mode="json")
        data["rig"] = str(self.rig_path)
        if self.rig_overlay_path is not None:
            data["rig_overlay"] = str(self.rig_overlay_path)
        if self.calibration_result_path is not None:
            data["uncertainty"]["calibration_result"] = str(self.calibration_result_path)
        if data["operating_cycle"]["start_position_mm"] is None:
            data["operating_cycle"]["start_position_mm"] = self.cycle().start_position_m * 1000.0
        if data["initial_temperature_degC"] is None:
            data["initial_temperature_degC"] = self.ambient_degC
        return data


def read_input_file(model: type[InputFile], path: Path, what: str) -> InputFile:
    """Read a YAML input file (``what``: scenario, calibration), validate it as ``model``, resolve its
    relative paths against the file's folder and check that its ``rig`` file exists.

    Raises
    ------
    UserInputError
        Any mistake, with one message naming the key, the value and what is allowed.
    """
    raw = load_yaml_mapping(path, what)
    obj = validate_or_raise(model, raw, f"{what} '{path}'")
    obj._base_dir = path.resolve().parent
    try:
        check_input_path(obj.rig_path, "rig", f"a shipped rig ({', '.join(shipped_rigs())}) or a rig YAML file "
                                              f"path relative to the {what} file")
    except UserInputError as exc:
        raise UserInputError(f"{what} '{path}': key 'rig' has value '{obj.rig}', but {exc}") from None
    return obj


def load_scenario(path: Path | str) -> Scenario:
    """Read, validate and resolve a scenario file (the rig is loaded and cross-checked too).

    Raises
    ------
    UserInputError
        Any mistake, with one message naming the key, the value and what is allowed.
    """
    path = Path(path)
    scenario = read_input_file(Scenario, path, "scenario")
    check_travel(scenario, scenario.rig_data, f"scenario '{path}'")
    return scenario


def check_travel(scenario: Scenario, rig: Rig, what: str) -> None:
    """The nuts stay in the rig's travel region over the whole operating cycle.

    Raises
    ------
    UserInputError
        Naming ``what`` (the file or sweep combination), the travel and what is allowed.
    """
    lo, hi = rig.nut_center_range_m()
    oc = scenario.operating_cycle
    start = lo if oc.start_position_mm is None else oc.start_position_mm / 1000.0
    end = start + oc.travel_length_mm / 1000.0
    if start < lo - 1e-12 or end > hi + 1e-12:
        raise UserInputError(
            f"{what}: key 'operating_cycle' moves the test nut from {start * 1000:.1f} to {end * 1000:.1f} mm; "
            f"allowed: within {lo * 1000:.1f} to {hi * 1000:.1f} mm (the rig's travel region less the nut system), "
            f"i.e. travel_length_mm <= {(hi - start) * 1000:.1f} from this start")
    z = scenario.load_cases.nut_position_m
    if z is not None and not lo - 1e-12 <= z <= hi + 1e-12:
        raise UserInputError(
            f"{what}: key 'load_cases.nut_position_m' has value {z!r}; allowed: a test-nut centre within "
            f"{lo:.4f} to {hi:.4f} m (the rig's travel region less the nut system)")
