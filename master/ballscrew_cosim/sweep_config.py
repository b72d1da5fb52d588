"""Sweep files: a base scenario and axes over scenario or rig keys, expanded into validated runs.

A sweep file is read like a scenario file (safe YAML, strict pydantic, every mistake one
:class:`ballscrew_rig.UserInputError` naming the key, the value and what is allowed; exit code 2)::

    name: speed_ambient
    base: wzl_500rpm_nuh.yaml            # scenario file, relative to the sweep file
    backend: inprocess                   # or fmu (the FMUs embed one rig: no rig.* axes then)
    fixed:                               # changes for every run (dotted keys)
      load_cases.axial_loads_N: [1000, 6000]
    grid:                                # full factorial, first axis slowest
      operating_cycle.max_speed_rpm: [250, 500, 1000, 2000]        # a list
      duration_s: {start: 3600, stop: 28800, num: 8}                # or a range: num or step
    sample:                              # a quasi-random design, crossed with the grid
      method: sobol                      # or latin_hypercube (scipy.stats.qmc)
      size: 16
      seed: 0
      axes:
        ambient_degC: {low: 15, high: 30}
        rig.preload.force_N: {low: 1500, high: 3500}
        friction.source: [stribeck_table, steinert]                 # a list: a choice per sample

Axis keys are dotted paths into the scenario schema (``operating_cycle.max_speed_rpm``,
``coupling`` with a mapping as value, ``thermal.parameter_overrides.nut_screw_factor``) or, with
the prefix ``rig.``, into the rig file (``rig.preload.force_N``, ``rig.spindle.sections[1].outer_diameter_m``).
The rig has no overlay mechanism in scenarios, so a run with rig axes gets its own resolved rig file
(the base rig with those values replaced, their ``source`` naming the sweep). Every combination is
validated as a scenario (and rig) before anything runs; a bad one is named with its axis values.
"""
from __future__ import annotations

import copy
import difflib
import hashlib
import itertools
import json
import math
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import Field, ValidationError, ValidationInfo, field_validator, model_validator

from ballscrew_rig import Rig, UserInputError, load_rig, load_yaml_mapping
from ballscrew_rig.paths import resolve_path
from ballscrew_rig.safe_yaml import check_input_path
from ballscrew_rig.validation import StrictModel, model_in, validate_or_raise

from . import __version__
from .scenario import Scenario, check_travel, load_scenario

RIG_PREFIX = "rig."
MAX_RUNS = 100_000
NOT_AXES = {"name": "the sweep names each run", "description": "not a simulation input",
            "rig": "rig values are swept through 'rig.<key>', e.g. rig.preload.force_N"}


class RangeAxis(StrictModel):
    """Evenly spaced values from ``start`` to ``stop`` (both included): ``num`` values, or every ``step``."""

    start: float = Field(allow_inf_nan=False)
    stop: float = Field(allow_inf_nan=False)
    num: int | None = Field(default=None, ge=2, le=10000, description="number of values, ends included")
    step: float | None = Field(default=None, gt=0, allow_inf_nan=False, description="spacing (linear only)")
    spacing: Literal["linear", "log"] = "linear"

    @model_validator(mode="after")
    def _one_of(self) -> RangeAxis:
        if (self.num is None) == (self.step is None):
            raise ValueError("allowed: exactly one of 'num' (number of values) or 'step' (their spacing)")
        if self.spacing == "log":
            if self.step is not None:
                raise ValueError("spacing 'log' with 'step'; allowed: 'num' with spacing 'log'")
            if not (self.start > 0 and self.stop > 0):
                raise ValueError(f"spacing 'log' from {self.start} to {self.stop}; allowed: start and stop > 0")
        if self.step is not None:
            n = (self.stop - self.start) / self.step
            if n < 0 or n > 10000:
                raise ValueError(f"step {self.step} from {self.start} to {self.stop} gives {n:.0f} values; "
                                 "allowed: stop >= start and at most 10000 values")
        return self

    def values(self) -> list[float]:
        if self.step is not None:
            n = math.floor((self.stop - self.start) / self.step + 1e-9) + 1
            return [_tidy(self.start + i * self.step) for i in range(n)]
        n = self.num or 2
        if self.spacing == "log":
            a, b = math.log(self.start), math.log(self.stop)
            return [_tidy(math.exp(a + (b - a) * i / (n - 1))) for i in range(n)]
        return [_tidy(self.start + (self.stop - self.start) * i / (n - 1)) for i in range(n)]


class SampleRange(StrictModel):
    """A continuous sample axis: values between ``low`` and ``high``."""

    low: float = Field(allow_inf_nan=False)
    high: float = Field(allow_inf_nan=False)
    spacing: Literal["linear", "log"] = "linear"
    integer: bool = Field(default=False, description="round down to whole numbers (each equally likely)")

    @model_validator(mode="after")
    def _ordered(self) -> SampleRange:
        if not self.low < self.high:
            raise ValueError(f"low = {self.low} is not below high = {self.high}; allowed: low < high")
        if self.spacing == "log" and self.low <= 0:
            raise ValueError(f"spacing 'log' from low = {self.low}; allowed: low > 0")
        return self

    def value(self, u: float) -> float:
        if self.integer:
            lo, hi = math.ceil(self.low), math.floor(self.high)
            return float(min(hi, lo + math.floor(u * (hi - lo + 1))))
        if self.spacing == "log":
            a, b = math.log(self.low), math.log(self.high)
            return _tidy(math.exp(a + (b - a) * u))
        return _tidy(self.low + (self.high - self.low) * u)




class SampleDesign(StrictModel):
    """A Latin hypercube or Sobol sample (``scipy.stats.qmc``) of ``size`` points over its axes."""

    method: Literal["latin_hypercube", "sobol"]
    size: int = Field(ge=1, le=MAX_RUNS, description="number of sample points")
    seed: int = Field(default=0, ge=0, description="seed of the (scrambled) design: same seed, same points")
    axes: dict[str, Any] = Field(min_length=1, description="axis key -> {low, high[, spacing, integer]} or a list of choices")

    @field_validator("size")
    @classmethod
    def _power_of_two(cls, size: int, info: ValidationInfo) -> int:
        if info.data.get("method") == "sobol" and size & (size - 1):
            raise ValueError(f"allowed with method 'sobol': a power of 2 (keeps the Sobol sequence balanced), "
                             f"e.g. {1 << max(0, size.bit_length() - 1)} or {1 << size.bit_length()}")
        return size

    def unit_points(self) -> list[list[float]]:
        from scipy.stats import qmc

        d = len(self.axes)
        if self.method == "sobol":
            pts = qmc.Sobol(d, scramble=True, seed=self.seed).random_base2(int(math.log2(self.size)))
        else:
            pts = qmc.LatinHypercube(d, seed=self.seed).random(self.size)
        return pts.tolist()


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
    backend: Literal["inprocess", "fmu"] = Field(
        default="inprocess", description="model objects in the worker (default) or the FMUs through FMPy")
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


@dataclass
class PlannedRun:
    """One combination of axis values, resolved and validated."""

    index: int
    values: dict[str, Any]
    run_id: str
    scenario_text: str
    rig_text: str
    scenario: Scenario = field(repr=False)

    def label(self) -> str:
        return ", ".join(f"{k} = {_short(v)}" for k, v in self.values.items())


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

    def plot_load_case_N(self) -> float:
        if self.spec.plots.load_case_N is not None:
            return float(self.spec.plots.load_case_N)
        loads = self.runs[0].scenario.load_cases.axial_loads_N
        return float(min(loads, key=abs))


def load_sweep(path: Path | str) -> Sweep:
    """Read, validate and expand a sweep file; every combination is validated as a scenario.

    Raises
    ------
    UserInputError
        Any mistake, with one message naming the key, the value (and the combination) and what is allowed.
    """
    path = Path(path)
    where = f"sweep '{path}'"
    raw = load_yaml_mapping(path, "sweep")
    spec: SweepFile = validate_or_raise(SweepFile, raw, where)
    base_path = resolve_path(path.resolve().parent, spec.base)
    try:
        check_input_path(base_path, "scenario", "a scenario YAML file path relative to the sweep file")
    except UserInputError as exc:
        raise UserInputError(f"{where}: key 'base' has value '{spec.base}', but {exc}") from None
    base_scn = load_scenario(base_path)
    base_raw = load_yaml_mapping(base_path, "scenario")
    rig_path = base_scn.rig_path
    rig_bytes = rig_path.read_bytes()
    rig_raw = load_yaml_mapping(rig_path, "rig")

    for section, keys in (("fixed", spec.fixed), ("grid", spec.grid),
                          ("sample.axes", spec.sample.axes if spec.sample else {})):
        for key in keys:
            _check_key(key, rig_raw, f"{where}: key '{section}.{key}'")
            if key.startswith(RIG_PREFIX) and spec.backend == "fmu":
                raise UserInputError(
                    f"{where}: key '{section}.{key}' changes the rig, but backend 'fmu' runs the FMUs, which embed "
                    "one rig; allowed: backend 'inprocess', or a scenario key (the preload: mechanics.preload_N)")

    grid_axes = {k: _parse_axis(v, RangeAxis, f"grid.{k}", where) for k, v in spec.grid.items()}
    sample_axes = {k: _parse_axis(v, SampleRange, f"sample.axes.{k}", where)
                   for k, v in (spec.sample.axes if spec.sample else {}).items()}
    combos = _combinations(spec, grid_axes, sample_axes)
    if len(combos) > MAX_RUNS:
        raise UserInputError(f"{where}: the axes give {len(combos)} runs; allowed: at most {MAX_RUNS}")

    # the base as the user wrote it; plots off in the runs unless the sweep file says otherwise
    base_raw = copy.deepcopy(base_raw)
    base_raw.setdefault("outputs", {})
    if isinstance(base_raw["outputs"], dict):
        base_raw["outputs"]["plots"] = False
        if isinstance(base_raw["outputs"].get("gif"), dict):
            base_raw["outputs"]["gif"]["enabled"] = False
    base_raw.pop("rig", None)

    base = _Base(scenario_raw=base_raw, rig_raw=rig_raw, rig_bytes=rig_bytes)
    rigs: dict[str, Rig] = {}
    runs = []
    for index, values in enumerate(combos):
        changes = {**spec.fixed, **values}
        what = f"{where}: combination {index} ({', '.join(f'{k} = {_short(v)}' for k, v in values.items())})"
        runs.append(_plan_run(spec, base, index, values, changes=changes, rigs=rigs, what=what))
    return Sweep(spec=spec, path=path.resolve(), base_path=base_path, runs=runs)


@dataclass(frozen=True)
class _Base:
    """What every run of a sweep starts from: the base scenario as a mapping (without its ``rig`` key,
    plots off) and the base rig as a mapping and as the file's bytes."""

    scenario_raw: dict
    rig_raw: dict
    rig_bytes: bytes


def _plan_run(spec: SweepFile, base: _Base, index: int, values: dict[str, Any], *, changes: dict[str, Any],
              rigs: dict[str, Rig], what: str) -> PlannedRun:
    """Run ``index`` of the sweep: ``base`` with ``changes`` (fixed keys and this run's ``values``); the
    rig of every distinct rig text is loaded once into the cache ``rigs``; ``what`` names the run in errors."""
    scn_raw = copy.deepcopy(base.scenario_raw)
    rig_changes = {k[len(RIG_PREFIX):]: v for k, v in changes.items() if k.startswith(RIG_PREFIX)}
    for key, value in changes.items():
        if not key.startswith(RIG_PREFIX):
            try:
                _set_path(scn_raw, _split(key), value)
            except (IndexError, KeyError, TypeError):
                raise UserInputError(f"{what}: key '{key}' indexes past a list of the base scenario; allowed: "
                                     "an index of a list the base scenario file itself holds") from None
    if rig_changes:
        new_rig = copy.deepcopy(base.rig_raw)
        for key, value in rig_changes.items():
            _set_rig_value(new_rig, _split(key), value, f"sweep '{spec.name}': {RIG_PREFIX}{key} = {_short(value)}")
        rig_text = ("# Resolved by `ballscrew sweep` from the base rig with "
                    + ", ".join(f"{RIG_PREFIX}{k} = {_short(v)}" for k, v in rig_changes.items()) + "\n"
                    + yaml.safe_dump(new_rig, sort_keys=False, allow_unicode=True))
    else:
        rig_text = base.rig_bytes.decode("utf-8")      # byte for byte: the FMUs recognise their embedded rig
    rig_digest = hashlib.sha256(rig_text.encode("utf-8")).hexdigest()
    rig = rigs.get(rig_digest)
    if rig is None:
        with tempfile.TemporaryDirectory(prefix="ballscrew_sweep_rig_") as tmp:
            p = Path(tmp) / "rig.yaml"
            p.write_text(rig_text, encoding="utf-8")
            try:
                rig = load_rig(p)
            except UserInputError as exc:
                raise UserInputError(f"{what}: the rig is invalid: {_strip_where(str(exc))}") from None
        rigs[rig_digest] = rig

    scn_raw["name"] = spec.name      # replaced by the run's name below
    scn_raw["rig"] = "rig.yaml"
    try:
        scenario = validate_or_raise(Scenario, scn_raw, "scenario")
    except UserInputError as exc:
        raise UserInputError(f"{what}: {_strip_where(str(exc))}") from None
    scenario._rig = rig
    check_travel(scenario, rig, what)

    run_id = run_hash(scenario, rig_digest, spec.backend)
    scn_raw["name"] = f"{spec.name}_{run_id[:10]}"
    scn_raw["description"] = (f"sweep '{spec.name}' combination {index}: "
                              + ", ".join(f"{k} = {_short(v)}" for k, v in values.items()))
    scenario = scenario.model_copy(update={"name": scn_raw["name"], "description": scn_raw["description"]})
    scenario._rig = rig
    text = yaml.safe_dump(scn_raw, sort_keys=False, allow_unicode=True)
    return PlannedRun(index=index, values=values, run_id=run_id, scenario_text=text, rig_text=rig_text,
                      scenario=scenario)


def run_hash(scenario: Scenario, rig_sha256: str, backend: str) -> str:
    """Content hash of a resolved run: every scenario value (defaults filled in; not the name or
    description), the rig file's content, the backend and the tool version."""
    data = scenario.model_dump(mode="json")
    for k in ("name", "description", "rig"):
        data.pop(k, None)
    payload = {"scenario": data, "rig_sha256": rig_sha256, "backend": backend, "ballscrew_cosim": __version__}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


# -- expansion ---------------------------------------------------------------------------------
def _parse_axis(value: Any, model: type[StrictModel], key: str, where: str) -> Any:
    """A list (kept), or a mapping validated as ``model`` (a range); one message naming the axis."""
    if isinstance(value, list):
        if not value:
            raise UserInputError(f"{where}: key '{key}' is an empty list; allowed: at least one value")
        return value
    if not isinstance(value, dict):
        raise UserInputError(f"{where}: key '{key}' has value {_short(value)}; allowed: a list of values or a "
                             f"mapping with keys {', '.join(model.model_fields)}")
    try:
        axis = model.model_validate(value)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        sub = ".".join(str(p) for p in err.get("loc", ()))
        full = key + (f".{sub}" if sub else "")
        if err.get("type") == "extra_forbidden":
            raise UserInputError(f"{where}: unknown key '{full}'. allowed keys here: "
                                 f"{', '.join(model.model_fields)}") from None
        msg = str(err.get("msg", "invalid value")).removeprefix("Value error, ")
        raise UserInputError(f"{where}: key '{full}' has value {_short(err.get('input'))}; {msg}") from None
    return axis.values() if isinstance(axis, RangeAxis) else axis


def _combinations(spec: SweepFile, grid_axes: dict[str, list], sample_axes: dict[str, Any]) -> list[dict[str, Any]]:
    grid_keys = list(grid_axes)
    grid = [dict(zip(grid_keys, combo)) for combo in itertools.product(*grid_axes.values())] if grid_keys else [{}]
    if spec.sample is None:
        return grid
    keys = list(sample_axes)
    points = []
    for u in spec.sample.unit_points():
        point = {}
        for key, x in zip(keys, u):
            axis = sample_axes[key]
            point[key] = axis[min(len(axis) - 1, int(x * len(axis)))] if isinstance(axis, list) else axis.value(x)
        points.append(point)
    return [{**g, **p} for g in grid for p in points]


# -- keys --------------------------------------------------------------------------------------
_KEY_PART = re.compile(r"^([^.\[\]]+)((?:\[\d+\])*)$")


def _split(key: str) -> list[str | int]:
    """``a.b[2].c`` -> ["a", "b", 2, "c"]."""
    parts: list[str | int] = []
    for piece in key.split("."):
        m = _KEY_PART.match(piece)
        if not m:
            raise UserInputError(f"key '{key}': part '{piece}' is not a name; allowed: dotted names with "
                                 "optional list indices, e.g. operating_cycle.max_speed_rpm or rig.spindle.sections[1].z_end_m")
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return parts


def _check_key(key: str, rig_raw: dict, where: str) -> None:
    """The key names a scenario field (through the schema) or a rig value (through the base rig)."""
    try:
        parts = _split(key)
    except UserInputError as exc:
        raise UserInputError(f"{where}: {exc}") from None
    if key.startswith(RIG_PREFIX):
        _check_rig_key(parts[1:], rig_raw, key, where)
        return
    if parts[0] in NOT_AXES:
        raise UserInputError(f"{where}: '{parts[0]}' cannot be swept ({NOT_AXES[parts[0]]}); allowed: other "
                             f"scenario keys ({', '.join(k for k in Scenario.model_fields if k not in NOT_AXES)}) "
                             "or rig.<key>")
    model: Any = Scenario
    for depth, part in enumerate(parts):
        if isinstance(part, int):
            continue
        if model is None:   # a free mapping (e.g. parameter_overrides): pydantic checks its keys
            return
        fields = model.model_fields
        if part not in fields:
            close = difflib.get_close_matches(str(part), list(fields), n=1, cutoff=0.6)
            hint = f" Did you mean '{'.'.join(map(str, parts[:depth] + [close[0]]))}'?" if close else ""
            raise UserInputError(f"{where}: unknown scenario key '{part}' in '{key}'.{hint} "
                                 f"allowed keys here: {', '.join(fields)}; rig values as rig.<key>")
        model = model_in(fields[part].annotation)
        nxt = parts[depth + 1] if depth < len(parts) - 1 else None
        if model is None and isinstance(nxt, str) and not _is_mapping(fields[part].annotation):
            raise UserInputError(f"{where}: '{'.'.join(map(str, parts[:depth + 1]))}' is a single value; "
                                 f"allowed: it as the whole key, not '{key}'")


def _check_rig_key(parts: list[str | int], rig_raw: dict, key: str, where: str) -> None:
    node: Any = rig_raw
    for depth, part in enumerate(parts):
        here = RIG_PREFIX + _join(parts[:depth])
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                n = len(node) if isinstance(node, list) else 0
                raise UserInputError(f"{where}: '{here}' has no item [{part}]; allowed: "
                                     + (f"an index 0..{n - 1}" if n else "no index (not a list)"))
            node = node[part]
            continue
        if isinstance(node, dict) and set(node) == {"value", "source"}:
            raise UserInputError(f"{where}: '{here}' is a single value; allowed: it as the whole key, not '{key}'")
        if not isinstance(node, dict) or part not in node:
            allowed = list(node) if isinstance(node, dict) else []
            close = difflib.get_close_matches(str(part), allowed, n=1, cutoff=0.6)
            hint = f" Did you mean '{close[0]}'?" if close else ""
            raise UserInputError(f"{where}: the base rig has no key '{part}' in '{key}'.{hint} "
                                 f"allowed keys here: {', '.join(map(str, allowed)) or '(none: a list, use [i])'}")
        node = node[part]
    if isinstance(node, dict) and set(node) != {"value", "source"}:
        raise UserInputError(f"{where}: '{key}' is a group of rig values; allowed: one of its values, e.g. "
                             f"{key}.{next(iter(node), '...')}")


def _set_path(data: dict, parts: list[str | int], value: Any) -> None:
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        if isinstance(part, int):
            node = node[part]
            continue
        if not isinstance(node.get(part), (dict, list)):
            node[part] = [] if isinstance(nxt, int) else {}
        node = node[part]
    node[parts[-1]] = copy.deepcopy(value)


def _set_rig_value(rig: dict, parts: list[str | int], value: Any, source: str) -> None:
    node: Any = rig
    for part in parts[:-1]:
        node = node[part]
    last = parts[-1]
    if isinstance(node[last], dict) and set(node[last]) == {"value", "source"}:
        node[last] = {"value": copy.deepcopy(value), "source": source}
    else:
        node[last] = copy.deepcopy(value)


# -- small helpers -----------------------------------------------------------------------------
def _is_mapping(annotation: Any) -> bool:
    if getattr(annotation, "__origin__", None) is dict:
        return True
    return any(_is_mapping(a) for a in getattr(annotation, "__args__", ()) or ())


def _join(parts: list[str | int]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (("." if out else "") + p)
    return out


def _strip_where(message: str) -> str:
    """'scenario: key ...' -> 'key ...' (the sweep names the combination instead)."""
    for prefix in ("scenario: ",):
        if message.startswith(prefix):
            return message[len(prefix):]
    return re.sub(r"^rig file '[^']*': ", "", message)


def _short(value: Any, limit: int = 60) -> str:
    text = json.dumps(value, separators=(",", ":")) if isinstance(value, (dict, list)) else (
        f"{value:g}" if isinstance(value, float) else str(value))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _tidy(x: float) -> float:
    """12 significant digits: 0.1 * 3 is 0.3 in the table and in the run's hash."""
    return float(f"{x:.12g}")
