"""``report.html`` of a sweep folder: one self-contained page from the files a sweep writes.

It reads ``results.csv`` (one row per combination and load case, :mod:`ballscrew_cosim.sweep.report`),
``plan.csv`` (the axes: its columns after ``combination`` and ``run_id``), ``sweep_summary.json``
and ``sweep.resolved.yaml`` when they are there, and ``plots/*.png``: the failed runs in a box at
the top, what was swept, the counts and the wall time, every plot inline, and the results table
(the axes and the main outputs per load case; every column is in ``results.csv``). Numbers carry
their exact value in ``data-value``, as in a run's report (:mod:`.report`).
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ballscrew_rig import UserInputError

from .html import esc, page, png_file_image, table, write_page
from .report import REPORT, number_text

RESULTS, PLAN, SUMMARY, RESOLVED = "results.csv", "plan.csv", "sweep_summary.json", "sweep.resolved.yaml"
SHOWN_COLUMNS = ("axial_load_N", "displacement_cold_um", "displacement_warm_um", "thermal_displacement_um",
                 "preload_cold_N", "preload_warm_N", "preload_loss_N", "preload_loss_pct", "T1_degC", "wall_time_s")
"""The outputs shown per row (after the combination and the axes)."""
MAX_ROWS = 2000
"""Rows of the results table on the page (a large sample would make a page of many MB; all are in results.csv)."""


def _cell(key: str, value: Any) -> Any:
    if hasattr(value, "item"):   # a NumPy scalar of the table
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return "" if value is None else str(value)
    if isinstance(value, float) and math.isnan(value):
        return ""
    return (number_text(key, float(value)), value)


def _read(folder: Path) -> dict[str, Any]:
    import pandas as pd
    import yaml

    path = folder / RESULTS
    if not path.is_file():
        raise UserInputError(f"sweep folder '{folder}' has no {RESULTS}; allowed: a folder written by ballscrew sweep")
    try:
        data: dict[str, Any] = {"results": pd.read_csv(path, keep_default_na=False, na_values=[""])}
        plan = folder / PLAN
        data["axes"] = [c for c in pd.read_csv(plan, nrows=0).columns if c not in ("combination", "run_id")] \
            if plan.is_file() else []
        data["summary"] = json.loads((folder / SUMMARY).read_text(encoding="utf-8")) if (folder / SUMMARY).is_file() else {}
        data["resolved"] = (yaml.safe_load((folder / RESOLVED).read_text(encoding="utf-8")) or {}) \
            if (folder / RESOLVED).is_file() else {}
    except (OSError, UnicodeDecodeError, ValueError, yaml.YAMLError) as exc:
        raise UserInputError(f"sweep folder '{folder}' cannot be read ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0]}); allowed: a folder written by ballscrew sweep") from None
    return data


def _failures_box(df: Any) -> str:
    if "status" not in df:
        return ""
    failed = df[df["status"].astype(str) != "ok"].drop_duplicates("run_id")
    if failed.empty:
        return f'<div class="box ok" id="failures">All {df["run_id"].nunique()} runs ok.</div>'
    items = "".join(f"<li>combination {esc(r.combination)} ({esc(r.run_id)}): {esc(r.status)}: {esc(r.message)}</li>"
                    for r in failed.itertuples())
    return f'<div class="box" id="failures"><strong>{len(failed)} run(s) failed</strong><ul>{items}</ul></div>'


def _overview_rows(data: dict[str, Any]) -> list[list[Any]]:
    s, resolved = data["summary"], data["resolved"]
    rows = [[k, _cell(k, s[k])] for k in ("combinations", "runs", "ran", "reused", "ok", "failed", "workers",
                                         "wall_time_s") if k in s]
    rows += [[f"axis {a}", str(resolved.get("grid", {}).get(a, (resolved.get("sample") or {}).get("axes", {}).get(a, "")))]
             for a in data["axes"]]
    rows += [[f"fixed {k}", str(v)] for k, v in (resolved.get("fixed") or {}).items()]
    rows += [[k, str(resolved[k])] for k in ("base", "backend") if k in resolved]
    return rows


def sweep_body(folder: Path, data: dict[str, Any]) -> str:
    df = data["results"]
    name = data["summary"].get("sweep") or data["resolved"].get("name") or folder.name
    columns = [c for c in ("combination", *data["axes"], *SHOWN_COLUMNS) if c in df.columns]
    shown = df.head(MAX_ROWS)
    rows = [[_cell(c, None if isinstance(v, float) and math.isnan(v) else v) for c, v in zip(columns, rec)]
            for rec in shown[columns].itertuples(index=False)]
    more = (f"<p class=\"muted\">The first {MAX_ROWS} of {len(df)} rows; every row and column is in "
            f"<code>{RESULTS}</code>.</p>") if len(df) > MAX_ROWS else \
        f'<p class="muted">Every column ({len(df.columns)}) is in <code>{RESULTS}</code>.</p>'
    pngs = sorted((folder / "plots").glob("*.png"))
    parts = [f"<h1>Sweep {esc(name)}</h1>", _failures_box(df),
             "<h2>What ran</h2>", table(("what", "value"), _overview_rows(data), "overview"),
             "<h2>Plots</h2>",
             *([png_file_image(p, p.stem.replace("_", " ")) for p in pngs] or ['<p class="muted">No plots.</p>']),
             "<h2>Results</h2>", table(columns, rows, "results"), more]
    return "\n".join(parts)


def write_sweep_report(folder: Path | str) -> Path:
    """Write ``report.html`` into the sweep folder ``folder`` (replacing one that is there); returns its path.

    Raises
    ------
    UserInputError
        ``folder`` has no readable ``results.csv``.
    """
    folder = Path(folder)
    data = _read(folder)
    name = data["summary"].get("sweep") or folder.name
    return write_page(folder / REPORT, page(f"ballscrew sweep report: {name}", sweep_body(folder, data)))
