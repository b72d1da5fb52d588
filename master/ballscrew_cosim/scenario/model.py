"""A scenario: one YAML file says everything about a run.

Parsed once into frozen pydantic objects; units are in the keys (``speed_rpm``, ``duration_s``,
``ambient_degC``) and converted to SI only through the properties of these objects. Every user
mistake raises :class:`ballscrew_rig.UserInputError` with one message naming the key, the value
and what is allowed.
"""
from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any, TypeVar

from pydantic import Field, PrivateAttr, field_validator, model_validator

from ballscrew_rig import PendulumCycle, Rig, ThermalParameterSet, UserInputError, load_rig, load_yaml_mapping
from ballscrew_rig.paths import resolve_rig_reference, shipped_rigs
from ballscrew_rig.safe_yaml import check_input_path
from ballscrew_rig.units import KELVIN_OFFSET_K, RPM_TO_RAD_S
from ballscrew_rig.validation import InputValueError, StrictModel, validate_or_raise

from .changes import KEY_EXAMPLE, set_key
from .limits import (MAX_DURATION_S, MAX_GIF_FRAMES, MAX_INITIAL_TEMPERATURE_DEGC, MAX_RECORDS,
                     MAX_THERMAL_INCREMENTS, MIN_TEMPERATURE_DEGC, SCENARIO_NAME_ALLOWED)
from .sections import (CouplingSettings, FmuSettings, FrictionSettings, LoadCases, MappingSettings,
                       MechanicsSettings, OperatingCycle, OutputSettings, ThermalSettings, UncertaintySettings)

InputFile = TypeVar("InputFile", bound="InputFileWithRig")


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
    def _time_grid(self) -> Scenario:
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
    def from_file(cls, path: Path | str) -> Scenario:
        """:func:`load_scenario`; :meth:`with_changes` then names the file in its errors, as the CLI does."""
        scenario = load_scenario(path)
        scenario._where = f"scenario '{path}'"
        return scenario

    @classmethod
    def from_dict(cls, data: dict, base_dir: Path | str = ".") -> Scenario:
        """A scenario from the mapping a scenario file holds, validated as the file is; relative paths
        (``rig``, ``rig_overlay``, ``uncertainty.calibration_result``) resolve against ``base_dir``."""
        return scenario_from_dict(data, base_dir=base_dir)

    def with_changes(self, **changes: object) -> Scenario:
        """This scenario with keys changed, validated as the file is (:func:`with_changes`:
        ``duration_s=600``, ``**{"operating_cycle.max_speed_rpm": 1000}``)."""
        return with_changes(self, changes)

    def with_fmi_version(self, version: int) -> Scenario:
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


def check_before_run(scenario: Scenario) -> None:
    """Mistakes that would otherwise show only after the simulation (raises UserInputError); here,
    not in :mod:`ballscrew_cosim.run`, so that ``ballscrew validate`` runs it without loading the
    co-simulation (pandas, the FMI layer)."""
    rng = scenario.outputs.gif.temperature_range_degC
    if rng is not None and not rng[0] < rng[1]:
        raise UserInputError(f"outputs.gif.temperature_range_degC {list(rng)}; allowed: [low, high] with low < high")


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


def scenario_from_dict(data: dict[str, Any], base_dir: Path | str = ".") -> Scenario:
    """A scenario from the mapping a scenario file holds (what ``yaml.safe_load`` of the file gives).

    Parameters
    ----------
    data
        The keys of a scenario file; not modified.
    base_dir
        Folder that relative paths in ``data`` (``rig``, ``rig_overlay``,
        ``uncertainty.calibration_result``) resolve against, as a file's folder does.

    Raises
    ------
    UserInputError
        Any mistake, named ``scenario: key '...' has value ...; allowed: ...``.
    """
    if not isinstance(data, dict):
        raise UserInputError(f"scenario: the data is a {type(data).__name__}; allowed: a mapping of scenario keys "
                             "(what a scenario file holds)")
    scenario = validate_or_raise(Scenario, copy.deepcopy(data), "scenario")
    scenario._base_dir = Path(base_dir).resolve()
    _check_rig_and_travel(scenario, "scenario")
    return scenario


def with_changes(scenario: Scenario, changes: dict[str, Any]) -> Scenario:
    """``scenario`` with ``changes`` applied, validated as the file is; ``scenario`` is not changed.

    The scenario's own keys (those its file or mapping set) with the changes applied are validated
    again as one mapping, so a bad key or value raises the error ``ballscrew validate`` prints for
    the same file.

    Parameters
    ----------
    scenario
        A validated scenario.
    changes
        Dotted scenario keys (the keys of sweep files, e.g. ``operating_cycle.max_speed_rpm``) and
        their new values. A mapping as the value sets the keys it names (``operating_cycle={
        "max_speed_rpm": 1000}`` is ``operating_cycle.max_speed_rpm=1000``); the other keys keep
        theirs. Any other value (a list too) replaces the value there.

    Raises
    ------
    UserInputError
        An unknown key or a bad value, with the message the CLI prints for the same mistake in the file.
    """
    raw = scenario.model_dump(mode="json", exclude_unset=True)
    where = scenario._where
    for key, value in changes.items():
        if not isinstance(key, str) or not key or any(not part for part in key.split(".")):
            raise UserInputError(f"{where}: change key {key!r}; allowed: {KEY_EXAMPLE}")
        set_key(raw, key.split("."), value, Scenario)
    new = validate_or_raise(Scenario, raw, where)
    new._base_dir, new._where = scenario._base_dir, where
    if (new.rig, new.rig_overlay) == (scenario.rig, scenario.rig_overlay):
        new._rig = scenario._rig   # the same rig (a sweep's run may carry one that is no file)
    _check_rig_and_travel(new, where)
    return new


def _check_rig_and_travel(scenario: Scenario, where: str) -> None:
    """The checks :func:`load_scenario` makes after validation: the rig file exists, the nuts stay in
    its travel region."""
    if scenario._rig is None:
        try:
            check_input_path(scenario.rig_path, "rig", f"a shipped rig ({', '.join(shipped_rigs())}) or a rig YAML "
                                                       "file path relative to the scenario file")
        except UserInputError as exc:
            raise UserInputError(f"{where}: key 'rig' has value '{scenario.rig}', but {exc}") from None
    check_travel(scenario, scenario.rig_data, where)
