"""Sweep files: a base scenario and axes over scenario or rig keys, expanded into validated runs.

A sweep file (``name``, ``base`` scenario, ``backend``, ``fixed`` keys, ``grid`` and ``sample``
axes; e.g. ``scenarios/sweep_speed_duration.yaml``) is read like a scenario file: every mistake is one
:class:`ballscrew_rig.UserInputError`. Each run gets one whole rig file: the base rig with the base
scenario's ``rig_overlay`` applied and, with ``rig.*`` axes, those values replaced. Every
combination is counted, then validated as a scenario before anything runs.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from ballscrew_rig import Rig, UserInputError, load_rig, load_yaml_mapping
from ballscrew_rig.overlay import apply_overlay, set_value, write_rig_with_overlay
from ballscrew_rig.paths import resolve_path
from ballscrew_rig.safe_yaml import check_input_path
from ballscrew_rig.units import RAD_S_TO_RPM
from ballscrew_rig.validation import StrictModel, validate_or_raise
from ballscrew_rig.vocabulary import Backend
from pydantic import Field, model_validator

from ..version import __version__
from ..scenario import Scenario, check_travel, load_scenario
from .axes import (
    MAX_RUNS,
    RangeAxis,
    SampleDesign,
    SampleRange,
    _short,
    combination_count,
    iter_combinations,
    parse_axis,
)
from .keys import RIG_PREFIX, _check_key, _set_path, _split

DEFAULT_SWEEP_BACKEND: Backend = "inprocess"
"""A sweep's runs use the model objects in the worker by default: rig axes need them (each FMU
embeds one rig), and a run needs no FMU build or load."""


class PlotSettings(StrictModel):
    enabled: bool = True
    load_case_N: float | None = Field(
        default=None, allow_inf_nan=False,
        description="axial load whose rows the plots show [N]; default: the base's smallest |load|")
    map_axes: tuple[str, str] | None = Field(
        default=None, description="the two axes of the map; default: the first two numeric axes")


class SweepFile(StrictModel):
    """A design study: runs of one base scenario with some keys changed."""

    name: str = Field(min_length=1, max_length=150, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    base: str = Field(min_length=1, description="the base scenario file, relative to the sweep file")
    backend: Backend = Field(
        default=DEFAULT_SWEEP_BACKEND, description="model objects in the worker (default) or the FMUs through FMPy")
    fixed: dict[str, Any] = Field(default_factory=dict, description="dotted key -> value for every run")
    grid: dict[str, Any] = Field(default_factory=dict, description="axis key -> list or {start, stop, num|step} (full factorial)")
    sample: SampleDesign | None = None
    retries: int = Field(default=3, ge=0, le=20, description="retries of a run whose task raised")
    plots: PlotSettings = Field(default_factory=PlotSettings)

    @model_validator(mode="after")
    def _axes(self) -> SweepFile:
        if not self.grid and self.sample is None:
            raise ValueError("no axis; allowed: at least one axis under 'grid' or 'sample.axes'")
        both = set(self.grid) & set(self.sample.axes if self.sample else {})
        if both:
            raise ValueError(f"axis '{min(both)}' is under 'grid' and under 'sample.axes'; allowed: one of them")
        return self

    def axis_keys(self) -> list[str]:
        return list(self.grid) + list(self.sample.axes if self.sample else {})


@dataclass(frozen=True)
class _Base:
    """What every run of a sweep starts from: the sweep file, the base scenario as a mapping (without
    its ``rig`` and ``rig_overlay`` keys, plots off), the base rig as a mapping (the overlay applied)
    and as text (decoded once: every run without rig axes shares this one string)."""

    spec: SweepFile
    scenario_raw: dict
    rig_raw: dict
    rig_text: str

    def changes(self, values: dict[str, Any]) -> dict[str, Any]:
        return {**self.spec.fixed, **values}

    def scenario_doc(self, values: dict[str, Any], what: str = "") -> dict:
        """The run's scenario mapping: the base with the fixed keys and ``values`` set (no name yet)."""
        doc = copy.deepcopy(self.scenario_raw)
        for key, value in self.changes(values).items():
            if not key.startswith(RIG_PREFIX):
                try:
                    _set_path(doc, _split(key), value)
                except (IndexError, KeyError, TypeError):
                    raise UserInputError(f"{what}: key '{key}' indexes past a list of the base scenario; allowed: "
                                         "an index of a list the base scenario file itself holds") from None
        doc["name"], doc["rig"] = self.spec.name, "rig.yaml"
        return doc

    def rig_text_for(self, values: dict[str, Any]) -> str:
        """The run's rig file: the base rig's text, or with rig axes the base with those values replaced."""
        rig_changes = {k[len(RIG_PREFIX):]: v for k, v in self.changes(values).items() if k.startswith(RIG_PREFIX)}
        if not rig_changes:
            return self.rig_text            # byte for byte: the FMUs recognise their embedded rig
        new_rig = copy.deepcopy(self.rig_raw)
        for key, value in rig_changes.items():
            set_value(new_rig, key, value, f"sweep '{self.spec.name}': {RIG_PREFIX}{key} = {_short(value)}")
        return ("# Resolved by `ballscrew sweep` from the base rig with "
                + ", ".join(f"{RIG_PREFIX}{k} = {_short(v)}" for k, v in rig_changes.items()) + "\n"
                + yaml.safe_dump(new_rig, sort_keys=False, allow_unicode=True))


@dataclass
class PlannedRun:
    """One combination of axis values, validated; its scenario and rig texts are made when asked for
    (a plan of 100000 runs holds no text per run)."""

    index: int
    values: dict[str, Any]
    run_id: str
    axial_loads_N: tuple[float, ...]
    load_case_nut_positions_m: tuple[float, float]
    """(cold, warm) test-nut centre of the load cases (:attr:`Scenario.load_case_nut_positions_m`)."""
    speed_final_rpm: float
    fmi_version: int
    base: _Base = field(repr=False)

    def label(self) -> str:
        return ", ".join(f"{k} = {_short(v)}" for k, v in self.values.items())

    def scenario_doc(self) -> dict:
        doc = self.base.scenario_doc(self.values)
        doc["name"] = f"{self.base.spec.name}_{self.run_id[:10]}"
        doc["description"] = f"sweep '{self.base.spec.name}' combination {self.index}: {self.label()}"
        return doc

    @property
    def scenario_text(self) -> str:
        return yaml.safe_dump(self.scenario_doc(), sort_keys=False, allow_unicode=True)

    @property
    def rig_text(self) -> str:
        return self.base.rig_text_for(self.values)

    @property
    def scenario(self) -> Scenario:
        """The run's scenario, validated again (with its rig)."""
        scenario = validate_or_raise(Scenario, self.scenario_doc(), "scenario")
        scenario._rig = rig_from_text(self.rig_text)
        return scenario


@dataclass
class Sweep:
    """A validated sweep: the file, its base scenario and every planned run (in combination order)."""

    spec: SweepFile
    path: Path
    base_path: Path
    runs: list[PlannedRun]

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def axes(self) -> list[str]:
        return self.spec.axis_keys()

    def unique_runs(self) -> list[PlannedRun]:
        """One planned run per run id (two combinations that resolve to the same scenario run once)."""
        seen: dict[str, PlannedRun] = {}
        for r in self.runs:
            seen.setdefault(r.run_id, r)
        return list(seen.values())

    def identity(self) -> str:
        """Content hash of the whole plan (name, axes, every combination's run id in order): a sweep
        folder holds the runs and the table of one plan."""
        payload = {"name": self.name, "axes": self.axes, "runs": [r.run_id for r in self.runs]}
        return hashlib.sha256(json.dumps(payload, separators=(",", ":")).encode("utf-8")).hexdigest()[:16]

    def plot_load_case_N(self) -> float:
        if self.spec.plots.load_case_N is not None:
            return float(self.spec.plots.load_case_N)
        return float(min(self.runs[0].axial_loads_N, key=abs))


_RIG_MEMO: dict[str, Rig] = {}
_RIG_MEMO_SIZE = 64


def rig_from_text(text: str) -> Rig:
    """The rig of a rig file's text (parsed and checked by :func:`ballscrew_rig.load_rig`); the last
    few distinct texts are kept parsed (a ``Rig`` is frozen), so memory does not grow with the sweep."""
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    rig = _RIG_MEMO.pop(digest, None)
    if rig is None:
        with tempfile.TemporaryDirectory(prefix="ballscrew_sweep_rig_") as tmp:
            p = Path(tmp) / "rig.yaml"
            p.write_text(text, encoding="utf-8")
            rig = load_rig(p)
    _RIG_MEMO[digest] = rig                       # most recent last
    while len(_RIG_MEMO) > _RIG_MEMO_SIZE:
        _RIG_MEMO.pop(next(iter(_RIG_MEMO)))
    return rig


def load_sweep(path: Path | str) -> Sweep:
    """Read, validate and expand a sweep file; every combination is validated as a scenario.

    Raises
    ------
    UserInputError
        Any mistake, with one message naming the key, the value (and the combination) and what is allowed.
    """
    path = Path(path)
    where = f"sweep '{path}'"
    spec: SweepFile = validate_or_raise(SweepFile, load_yaml_mapping(path, "sweep"), where)
    base_path = resolve_path(path.resolve().parent, spec.base)
    try:
        check_input_path(base_path, "scenario", "a scenario YAML file path relative to the sweep file")
    except UserInputError as exc:
        raise UserInputError(f"{where}: key 'base' has value '{spec.base}', but {exc}") from None
    base_scn = load_scenario(base_path)
    base = _read_base(spec, base_scn, load_yaml_mapping(base_path, "scenario"))
    for section, keys in (("fixed", spec.fixed), ("grid", spec.grid),
                          ("sample.axes", spec.sample.axes if spec.sample else {})):
        for key in keys:
            _check_key(key, base.rig_raw, f"{where}: key '{section}.{key}'")
            if key.startswith(RIG_PREFIX) and spec.backend == "fmu":
                raise UserInputError(
                    f"{where}: key '{section}.{key}' changes the rig, but backend 'fmu' runs the FMUs, which embed "
                    "one rig; allowed: backend 'inprocess', or a scenario key (the preload: mechanics.preload_N)")

    grid_axes = {k: parse_axis(v, RangeAxis, f"grid.{k}", where) for k, v in spec.grid.items()}
    sample_axes = {k: parse_axis(v, SampleRange, f"sample.axes.{k}", where)
                   for k, v in (spec.sample.axes if spec.sample else {}).items()}
    count = combination_count(grid_axes, spec.sample)     # before any combination is made
    if count > MAX_RUNS:
        raise UserInputError(f"{where}: the axes give {count} runs; allowed: at most {MAX_RUNS}")
    _check_plot_axes(spec, grid_axes, sample_axes, where)
    runs = [_plan_run(base, index, values, f"{where}: combination {index} ("
                      + ", ".join(f"{k} = {_short(v)}" for k, v in values.items()) + ")")
            for index, values in enumerate(iter_combinations(grid_axes, spec.sample, sample_axes))]
    _check_plot_load(spec, runs, where)
    return Sweep(spec=spec, path=path.resolve(), base_path=base_path, runs=runs)


def _read_base(spec: SweepFile, base_scn: Scenario, base_raw: dict) -> _Base:
    """The base of every run: the scenario as the user wrote it, plots off in the runs, and its rig
    with its ``rig_overlay`` applied (a run's folder has no overlay file: the run's rig carries the values)."""
    rig_path, overlay = base_scn.rig_path, base_scn.rig_overlay_path
    rig_raw = load_yaml_mapping(rig_path, "rig")
    if overlay is None:
        rig_text = rig_path.read_bytes().decode("utf-8")
    else:  # the text `ballscrew run` embeds in the FMUs for this scenario: the same FMUs serve both
        rig_raw = apply_overlay(rig_raw, overlay)
        with tempfile.TemporaryDirectory(prefix="ballscrew_sweep_rig_") as tmp:
            rig_text = write_rig_with_overlay(rig_path, overlay, Path(tmp) / "rig.yaml").read_text(encoding="utf-8")
    base_raw = copy.deepcopy(base_raw)
    base_raw.setdefault("outputs", {})
    if isinstance(base_raw["outputs"], dict):
        base_raw["outputs"]["plots"] = False
        if isinstance(base_raw["outputs"].get("gif"), dict):
            base_raw["outputs"]["gif"]["enabled"] = False
    for key in ("rig", "rig_overlay"):
        base_raw.pop(key, None)
    return _Base(spec=spec, scenario_raw=base_raw, rig_raw=rig_raw, rig_text=rig_text)


def _plan_run(base: _Base, index: int, values: dict[str, Any], what: str) -> PlannedRun:
    """Run ``index`` of the sweep, validated (scenario, rig, travel); ``what`` names it in errors."""
    doc = base.scenario_doc(values, what)
    rig_text = base.rig_text_for(values)
    try:
        rig = rig_from_text(rig_text)
    except UserInputError as exc:
        raise UserInputError(f"{what}: the rig is invalid: {_strip_where(str(exc))}") from None
    try:
        scenario = validate_or_raise(Scenario, doc, "scenario")
    except UserInputError as exc:
        raise UserInputError(f"{what}: {_strip_where(str(exc))}") from None
    scenario._rig = rig
    check_travel(scenario, rig, what)
    rig_digest = hashlib.sha256(rig_text.encode("utf-8")).hexdigest()
    return PlannedRun(index=index, values=values, run_id=run_hash(scenario, rig_digest, base.spec.backend),
                      axial_loads_N=tuple(float(f) for f in scenario.load_cases.axial_loads_N),
                      load_case_nut_positions_m=scenario.load_case_nut_positions_m,
                      speed_final_rpm=abs(scenario.cycle().spindle_speed(scenario.duration_s)) * RAD_S_TO_RPM,
                      fmi_version=int(scenario.fmu.fmi_version), base=base)


def _check_plot_axes(spec: SweepFile, grid_axes: dict, sample_axes: dict, where: str) -> None:
    """``plots.map_axes`` must name two different numeric axes of this sweep."""
    pair = spec.plots.map_axes
    if pair is None:
        return
    axes = {**grid_axes, **sample_axes}
    numeric = [k for k, a in axes.items()
               if not isinstance(a, list) or all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in a)]
    for key in pair:
        if key not in numeric or pair[0] == pair[1]:
            raise UserInputError(f"{where}: key 'plots.map_axes' has value {list(pair)}; allowed: two different "
                                 f"numeric axes of this sweep ({', '.join(numeric) or 'none'})")


def _check_plot_load(spec: SweepFile, runs: list[PlannedRun], where: str) -> None:
    """``plots.load_case_N`` must be a load case of some run (else the plots would show no rows)."""
    load = spec.plots.load_case_N
    if load is None or not spec.plots.enabled:
        return
    loads = sorted({f for r in runs for f in r.axial_loads_N})
    if not any(math.isclose(load, f, rel_tol=1e-9, abs_tol=1e-9) for f in loads):
        raise UserInputError(f"{where}: key 'plots.load_case_N' has value {load:g}; allowed: an axial load of the "
                             f"runs' load cases ({', '.join(f'{f:g}' for f in loads[:20])})")


def run_hash(scenario: Scenario, rig_sha256: str, backend: str) -> str:
    """Content hash of a resolved run: every scenario value (defaults filled in; not the name or
    description), the rig file's content, the backend and the tool version."""
    data = scenario.model_dump(mode="json")
    for k in ("name", "description", "rig"):
        data.pop(k, None)
    payload = {"scenario": data, "rig_sha256": rig_sha256, "backend": backend, "ballscrew_cosim": __version__}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


# -- small helpers -----------------------------------------------------------------------------
def _strip_where(message: str) -> str:
    """'scenario: key ...' -> 'key ...' (the sweep names the combination instead)."""
    for prefix in ("scenario: ",):
        if message.startswith(prefix):
            return message[len(prefix):]
    return re.sub(r"^rig file '[^']*': ", "", message)


