"""The folder of a sweep: what may be in it, whose it is, and which of its runs can be reused."""
from __future__ import annotations

import hashlib
import json
import math
import re
from pathlib import Path
from typing import Any

import yaml
from ballscrew_rig import UserInputError

from ..output_folder import _kind

SWEEP_FILES = frozenset({"plan.csv", "sweep.resolved.yaml", "results.csv", "results.parquet", "sweep_summary.json",
                         "report.html"})
SWEEP_PLOTS, SWEEP_RUNS = "plots", "runs"
RUN_ENTRY_FILES = frozenset({"scenario.yaml", "rig.yaml", "summary.json", "failure.json", "timeseries.csv",
                             "exchanges.csv", "scenario.resolved.yaml"})
RUN_ID = re.compile(r"^[0-9a-f]{16}$")
LEFTOVER = re.compile(r"^\..+\.\d+-[0-9a-f]{8}\.tmp$")
"""A file a killed sweep left while writing (:func:`ballscrew_cosim.files.write_bytes_umask`)."""
SEAL_KEY = "sweep_run"
LOAD_CASE_KEYS = ("displacement_cold_um", "displacement_warm_um", "preload_cold_N", "preload_warm_N")


def _refuse(out: Path, what: str) -> UserInputError:
    return UserInputError(f"sweep folder '{out}' {what}; allowed: a new folder, an empty one or the folder of "
                          "this same sweep (to resume it); another sweep or a damaged folder: choose another --out")


def _foreign(entry: Path, out: Path, why: str) -> UserInputError:
    return _refuse(out, f"holds '{entry.relative_to(out)}' ({_kind(entry)}), {why}")


def check_sweep_folder(out: Path, identity: str) -> None:
    """Refuse a folder that is not this sweep's (Notes below), before any run.

    Raises
    ------
    UserInputError
        A file where a folder belongs (or the reverse), an entry no sweep writes, another sweep's folder.

    Notes
    -----
    A sweep folder is filled run by run (an interrupted sweep resumes), so unlike a run's folder it is
    not replaced as a whole; it follows the same rules otherwise (:mod:`ballscrew_cosim.output_folder`):

    - it is locked while a sweep writes it (a second sweep fails at once);
    - it holds only what a sweep writes, each entry of the kind a sweep writes (``runs/<id>`` a folder,
      ``summary.json`` a file ...): anything else (a run's ``timeseries.csv``, a damaged entry) is
      refused with one message naming it, before any run;
    - it holds one plan: ``sweep.resolved.yaml`` records the plan's identity
      (:meth:`ballscrew_cosim.sweep.config.Sweep.identity`); another sweep into it is refused (its
      runs would mix with this one's and its table replace this one's);
    - every file is written whole (a new file renamed over the old one); a run's ``summary.json`` is
      written last and sealed (:func:`seal_summary`): a resume reuses it only if the seal proves it is
      the complete, unchanged summary of that very run (:func:`reusable_summary`).
    """
    if not out.exists():
        return
    if not out.is_dir():
        raise _refuse(out, f"is {_kind(out)}, not a folder")
    for entry in sorted(out.iterdir()):
        kind = _kind(entry)
        if entry.name in SWEEP_FILES and kind == "a file" or LEFTOVER.match(entry.name):
            continue
        if entry.name == SWEEP_PLOTS and kind == "a folder":
            for plot in sorted(entry.iterdir()):
                if not (plot.suffix == ".png" and _kind(plot) == "a file"):
                    raise _foreign(plot, out, "which no sweep writes")
            continue
        if entry.name == SWEEP_RUNS and kind == "a folder":
            _check_runs(entry, out)
            continue
        why = "which no sweep writes" if entry.name not in SWEEP_FILES | {SWEEP_PLOTS, SWEEP_RUNS} else \
            f"where a sweep writes {'a folder' if entry.name in (SWEEP_PLOTS, SWEEP_RUNS) else 'a file'}"
        raise _foreign(entry, out, why)
    _check_identity(out, identity)


def _check_runs(runs: Path, out: Path) -> None:
    for folder in sorted(runs.iterdir()):
        if not RUN_ID.match(folder.name):
            raise _foreign(folder, out, "which no sweep writes (run folders are named by their 16-digit run id)")
        if _kind(folder) != "a folder":
            raise _foreign(folder, out, "where a sweep writes a run's folder")
        for item in sorted(folder.iterdir()):
            if LEFTOVER.match(item.name):
                continue
            if item.name not in RUN_ENTRY_FILES:
                raise _foreign(item, out, "which no sweep writes")
            if _kind(item) != "a file":
                raise _foreign(item, out, "where a sweep writes a file")


def _check_identity(out: Path, identity: str) -> None:
    """The folder's ``sweep.resolved.yaml`` names this plan; a folder with results but without it is refused."""
    resolved = out / "sweep.resolved.yaml"
    if not resolved.is_file():
        written = [p.name for p in out.iterdir() if p.name in SWEEP_FILES or p.name == SWEEP_RUNS and any(p.iterdir())]
        if written:
            raise _refuse(out, f"holds '{sorted(written)[0]}' but no sweep.resolved.yaml, so whose runs it holds is "
                               "unknown")
        return
    try:
        doc = yaml.safe_load(resolved.read_text(encoding="utf-8"))
    except (OSError, ValueError, yaml.YAMLError):
        doc = None
    found = doc.get("sweep_id") if isinstance(doc, dict) else None
    name = doc.get("name") if isinstance(doc, dict) else None
    if found is None:
        raise _refuse(out, f"holds a sweep.resolved.yaml without a plan identity (sweep '{name}' of an earlier "
                           "version, or a damaged file), so whose runs it holds is unknown")
    if found != identity:
        raise _refuse(out, f"holds the runs of another sweep ('{name}', plan {found}; this one is plan {identity})")


def summary_digest(summary: dict[str, Any]) -> str:
    """SHA-256 of a summary's canonical JSON, its seal left out."""
    body = {k: v for k, v in summary.items() if k != SEAL_KEY}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
                          .encode("utf-8")).hexdigest()


def seal_summary(summary: dict[str, Any], run_id: str) -> dict[str, Any]:
    """The summary with its seal: the run id it belongs to and the digest of everything else."""
    body = {k: v for k, v in summary.items() if k != SEAL_KEY}
    return {**body, SEAL_KEY: {"run_id": run_id, "sha256": summary_digest(body)}}


def reusable_summary(folder: Path, run_id: str, axial_loads_N: tuple[float, ...]) -> dict[str, Any] | None:
    """The run's ``summary.json`` if it is this run's, unchanged and complete; None otherwise (run it again).

    Its seal names ``run_id`` and matches its content; it holds one load case per axial load of the
    run's scenario, in order, each with finite displacements and preloads.
    """
    try:
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(summary, dict):
        return None
    seal = summary.get(SEAL_KEY)
    if not isinstance(seal, dict) or seal.get("run_id") != run_id:
        return None
    try:
        if seal.get("sha256") != summary_digest(summary):
            return None
    except (TypeError, ValueError):   # NaN or a non-JSON value inside
        return None
    cases = summary.get("load_cases")
    if not isinstance(cases, list) or len(cases) != len(axial_loads_N):
        return None
    for case, load in zip(cases, axial_loads_N):
        if not isinstance(case, dict) or not _number(case.get("axial_load_N")) or case["axial_load_N"] != load:
            return None
        if not all(_number(case.get(key)) for key in LOAD_CASE_KEYS):
            return None
    return summary


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
