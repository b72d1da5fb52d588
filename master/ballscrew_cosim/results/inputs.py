"""Reading what ``compare`` compares: a results folder, a ``summary.json`` or a time-series CSV.

Everything becomes a :class:`ResultSet`: scalars by dotted key (load cases keyed by their load,
``load_cases.1000N.displacement_warm_um``) and time series by ``<file stem>.<column>`` against the
file's ``time_s`` column. Any file that cannot be read is a user mistake (exit 2) naming the file.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from ballscrew_rig import UserInputError

SUMMARY = "summary.json"
SERIES_FILES = ("timeseries.csv", "exchanges.csv")
TIME_COLUMN = "time_s"
MAX_BYTES = 512 * 1024 * 1024
"""Largest input file read [bytes]: a 3 h run at 1 s records is a few MB."""


@dataclass(frozen=True)
class Series:
    """One time series: times [s] (non-decreasing) and values."""

    time_s: np.ndarray
    values: np.ndarray


@dataclass
class ResultSet:
    """What one side of a comparison holds."""

    source: Path
    kind: str                          # "folder", "summary" or "csv"
    scenario: str | None = None
    scalars: dict[str, Any] = field(default_factory=dict)
    series: dict[str, Series] = field(default_factory=dict)


def load_case_label(load_N: float) -> str:
    """The key part of one load case: its axial load, ``1000N`` (``1000.5N`` when fractional)."""
    return f"{load_N:g}N"


def flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """Every leaf of a summary by dotted key; ``load_cases`` keyed by load, other lists by ``[i]``."""
    out: dict[str, Any] = {}
    if isinstance(value, dict):
        for k, v in value.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if k == "load_cases" and not prefix and isinstance(v, list):
                for case in v:
                    label = load_case_label(float(case.get("axial_load_N", math.nan))) if isinstance(case, dict) else "?"
                    out.update(flatten(case, f"{key}.{label}"))
            else:
                out.update(flatten(v, key))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out.update(flatten(v, f"{prefix}[{i}]"))
    else:
        out[prefix] = value
    return out


def _check_file(path: Path, what: str) -> None:
    if not path.is_file():
        raise UserInputError(f"{what} '{path}' is not a file; allowed: a results folder, a summary.json "
                             "or a time-series CSV written by ballscrew run")
    if path.stat().st_size > MAX_BYTES:
        raise UserInputError(f"{what} '{path}' is {path.stat().st_size} bytes; allowed: at most {MAX_BYTES}")


def read_summary(path: Path, what: str) -> dict[str, Any]:
    """A summary.json as a dict (exit 2 if it is not JSON or not an object)."""
    _check_file(path, what)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserInputError(f"{what} '{path}' cannot be read as JSON ({exc}); allowed: a summary.json "
                             "written by ballscrew run") from None
    if not isinstance(data, dict):
        raise UserInputError(f"{what} '{path}' holds a JSON {type(data).__name__}; allowed: a JSON object "
                             "(a summary.json written by ballscrew run)")
    return data


def read_series(path: Path, what: str, prefix: str) -> dict[str, Series]:
    """Every numeric column of a CSV against its ``time_s`` column, keyed ``<prefix>.<column>``."""
    import pandas as pd

    _check_file(path, what)
    try:
        table = pd.read_csv(path)
    except (OSError, UnicodeDecodeError, ValueError, pd.errors.ParserError) as exc:
        raise UserInputError(f"{what} '{path}' cannot be read as CSV ({str(exc).splitlines()[0]}); allowed: a "
                             "CSV with a header row and a time_s column") from None
    if TIME_COLUMN not in table.columns:
        raise UserInputError(f"{what} '{path}' has no column '{TIME_COLUMN}' (columns: "
                             f"{', '.join(map(str, table.columns[:8]))}); allowed: a CSV with a time_s column")
    numeric = table.apply(pd.to_numeric, errors="coerce")
    bad = [c for c in table.columns if numeric[c].isna().sum() > table[c].isna().sum()]
    if bad:
        raise UserInputError(f"{what} '{path}': column '{bad[0]}' has values that are not numbers; allowed: "
                             "numbers only")
    t = numeric[TIME_COLUMN].to_numpy(dtype=float)
    if t.size == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise UserInputError(f"{what} '{path}': column '{TIME_COLUMN}' is empty, not finite or decreasing; "
                             "allowed: non-decreasing finite times")
    return {f"{prefix}.{c}": Series(t, numeric[c].to_numpy(dtype=float))
            for c in table.columns if c != TIME_COLUMN}


def load_results(path: Path | str, what: str, series_prefix: str | None = None) -> ResultSet:
    """A results folder (``summary.json`` and, when there, ``timeseries.csv`` and ``exchanges.csv``),
    a ``summary.json`` file, or one CSV file (``series_prefix``: the key prefix; default the file's stem)."""
    path = Path(path)
    if path.is_dir():
        summary = read_summary(path / SUMMARY, what)
        rs = ResultSet(path, "folder", scenario=_scenario_name(summary), scalars=flatten(summary))
        for name in SERIES_FILES:
            if (path / name).exists():
                rs.series.update(read_series(path / name, what, Path(name).stem))
        return rs
    if path.suffix.lower() == ".json":
        summary = read_summary(path, what)
        return ResultSet(path, "summary", scenario=_scenario_name(summary), scalars=flatten(summary))
    if path.suffix.lower() == ".csv":
        return ResultSet(path, "csv", series=read_series(path, what, series_prefix or path.stem))
    if not path.exists():
        raise UserInputError(f"{what} '{path}' does not exist; allowed: a results folder, a summary.json or a CSV file")
    raise UserInputError(f"{what} '{path}' is neither a folder, a .json nor a .csv file; allowed: a results folder, "
                         "a summary.json or a time-series CSV")


def _scenario_name(summary: dict[str, Any]) -> str | None:
    name = summary.get("scenario")
    return name if isinstance(name, str) else None
