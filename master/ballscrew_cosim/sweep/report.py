"""The results of a sweep: one table (Parquet and CSV) and the plots made from it."""
from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..coupling.protocol import SENSOR_NAMES
from .config import Sweep

RESULT_COLUMNS = (
    "axial_load_N", "cold_nut_position_mm", "warm_nut_position_mm", "speed_final_rpm", "displacement_cold_um", "displacement_warm_um",
    "thermal_displacement_um", "sensor_displacement_cold_um", "sensor_displacement_warm_um",
    "preload_cold_N", "preload_warm_N", "preload_loss_N", "preload_loss_pct",
    "stiffness_cold_N_um", "stiffness_warm_N_um",
    "nut_friction_torque_Nm", "nut_friction_torque_cold_Nm", "nut_friction_torque_warm_Nm",
)
PARQUET_HINT = "add 'pyarrow>=15' to the dependencies in pyproject.toml"


def build_table(sweep: Sweep, records: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """The table of a sweep from each run's record (``status``, ``message``, ``summary``, ``reused``).

    Notes
    -----
    One row per combination and load case. Columns: ``combination``, ``run_id``, ``status``,
    ``message``, ``reused`` (result from an earlier invocation), the axes (one column each, named by
    the axis key, its unit in the key), then per load case ``axial_load_N``, ``displacement_cold_um``,
    ``displacement_warm_um``, ``thermal_displacement_um`` (warm - cold), ``preload_cold_N``,
    ``preload_warm_N``, ``preload_loss_N`` (cold - warm; negative: the warm drive gained preload),
    ``preload_loss_pct``, ``stiffness_cold_N_um`` and ``stiffness_warm_N_um`` (load / displacement),
    ``sensor_displacement_cold_um`` and ``sensor_displacement_warm_um`` (what the rig's displacement
    sensor reads, beside ``displacement_*_um``, the test nut relative to the thread next to it),
    ``cold_nut_position_mm`` and ``warm_nut_position_mm`` (where the load cases are solved: where the
    cycle starts and where it ends, or both at ``load_cases.nut_position_m``), ``speed_final_rpm`` (the
    spindle speed at the end),
    the nut friction torque (``nut_friction_torque_Nm`` fed to the thermal model at the end, and the
    mechanical model's cold and warm values), the final sensors ``T1_degC`` .. ``T18_degC``, the heat
    flows of the last increment ``*_W``, ``energy_balance_error``, ``stored_energy_J``, ``coupling_method``,
    ``exchange_steps``, ``backend``, ``mechanical_solves``, ``warnings`` and ``wall_time_s`` (of the run
    on its worker). A failed run keeps its rows (one per load case of its scenario) with empty results.

    Plots (matplotlib, Agg): ``plots/axis_<key>.png`` per axis, preload loss and warm displacement
    against the axis for one load case; ``plots/map_<a>__<b>.png``, both quantities over two axes.
    """
    rows = []
    for run in sweep.runs:
        rec = records.get(run.run_id, {"status": "not_run", "message": "", "summary": None, "reused": False})
        head = {"combination": run.index, "run_id": run.run_id, "status": rec["status"],
                "message": rec.get("message", ""), "reused": bool(rec.get("reused", False))}
        where = {"cold_nut_position_mm": 1000.0 * run.load_case_nut_positions_m[0],
                 "warm_nut_position_mm": 1000.0 * run.load_case_nut_positions_m[1],
                 "speed_final_rpm": run.speed_final_rpm}
        summary = rec.get("summary")
        if summary is None:
            for load in run.axial_loads_N:
                rows.append({**head, **run.values, "axial_load_N": float(load), **where})
            continue
        rows.extend({**head, **run.values, **r, **where} for r in summary_rows(summary))
    df = pd.DataFrame(rows)
    front = list(head) + sweep.axes
    known = [c for c in RESULT_COLUMNS if c in df.columns]
    df = df[front + known + [c for c in df.columns if c not in front and c not in known]]
    for key in sweep.axes:
        df[key] = _axis_column([r.values[key] for r in sweep.runs], df[key])
    for col in ("status", "message", "run_id"):
        df[col] = df[col].astype(str)
    return df


def summary_rows(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per load case of a run's ``summary.json``."""
    friction = summary.get("nut_friction_torque_Nm") or {}
    common: dict[str, Any] = {
        "nut_friction_torque_Nm": _num(friction.get("to_thermal_final")),
        "nut_friction_torque_cold_Nm": _num(friction.get("mechanical_cold")),
        "nut_friction_torque_warm_Nm": _num(friction.get("mechanical_warm")),
    }
    sensors = summary.get("sensors_degC") or {}
    for name in SENSOR_NAMES:
        common[f"{name}_degC"] = _num(sensors.get(name))
    for name, value in (summary.get("heat_flows_W") or {}).items():
        common[f"{name}_W"] = _num(value)
    common.update({
        "energy_balance_error": _num(summary.get("energy_balance_error")),
        "stored_energy_J": _num(summary.get("stored_energy_J")),
        "coupling_method": str(summary.get("coupling", "")),
        "exchange_steps": int(summary.get("exchange_steps", 1)),
        "backend": str(summary.get("backend", "")),
        "mechanical_solves": int(summary.get("mechanical_solves", 0)),
        "warnings": "; ".join(summary.get("warnings") or []),
        "wall_time_s": _num(summary.get("wall_time_s")),
    })
    rows = []
    for lc in summary.get("load_cases", []):
        load = float(lc["axial_load_N"])
        d_cold, d_warm = _num(lc["displacement_cold_um"]), _num(lc["displacement_warm_um"])
        p_cold, p_warm = _num(lc["preload_cold_N"]), _num(lc["preload_warm_N"])
        rows.append({
            "axial_load_N": load,
            "displacement_cold_um": d_cold, "displacement_warm_um": d_warm,
            "thermal_displacement_um": d_warm - d_cold,
            "sensor_displacement_cold_um": _num(lc.get("sensor_displacement_cold_um")),
            "sensor_displacement_warm_um": _num(lc.get("sensor_displacement_warm_um")),
            "preload_cold_N": p_cold, "preload_warm_N": p_warm,
            "preload_loss_N": p_cold - p_warm,
            "preload_loss_pct": 100.0 * (p_cold - p_warm) / p_cold if p_cold else math.nan,
            "stiffness_cold_N_um": load / d_cold if load and d_cold else math.nan,   # none at 0 N
            "stiffness_warm_N_um": load / d_warm if load and d_warm else math.nan,
            **common,
        })
    return rows


def write_table(df: pd.DataFrame, out_dir: Path) -> dict[str, Path | str]:
    """``results.csv`` always; ``results.parquet`` when a Parquet engine (pyarrow) is installed."""
    from ..files import atomic_path

    out: dict[str, Path | str] = {}
    csv = out_dir / "results.csv"
    with atomic_path(csv) as tmp:        # each file whole: the old table or the new one
        df.to_csv(tmp, index=False)      # shortest round-trip floats: the CSV holds the same numbers
    out["csv"] = csv
    pq = out_dir / "results.parquet"
    try:
        with atomic_path(pq) as tmp:
            df.to_parquet(tmp, index=False)
        out["parquet"] = pq
    except ImportError:
        pq.unlink(missing_ok=True)
        out["parquet"] = f"not written: no Parquet engine installed ({PARQUET_HINT})"
    return out


# -- plots -----------------------------------------------------------------------------------
QUANTITIES = (("preload_loss_N", "preload loss, cold - warm [N] (< 0: gained)"),
              ("displacement_warm_um", "warm displacement [um]"))


def write_plots(sweep: Sweep, df: pd.DataFrame, plot_dir: Path) -> list[Path]:
    """Per axis: preload loss and warm displacement against it; a map over two axes. Returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    load = sweep.plot_load_case_N()
    rows = df[(df["status"] == "ok") & np.isclose(df["axial_load_N"].astype(float), load)]
    if rows.empty:
        return []
    axes = [k for k in sweep.axes if rows[k].nunique() > 1]
    if not axes:  # one value per axis: nothing to plot against (and no empty plots folder)
        return []
    plot_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for key in axes:
        fig, panels = plt.subplots(1, 2, figsize=(12, 4.2), layout="constrained")
        for ax, (col, label) in zip(panels, QUANTITIES):
            title = _axis_panel(ax, rows, key, [k for k in axes if k != key], col)
            ax.set_xlabel(key)
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        if title:                      # one legend for both panels, beside them
            handles, labels = panels[0].get_legend_handles_labels()
            fig.legend(handles, labels, title=title, loc="outside right upper", fontsize=8, title_fontsize=8)
        fig.suptitle(f"sweep {sweep.name}: load case {load:g} N, {len(rows)} runs")
        path = plot_dir / f"axis_{_safe(key)}.png"
        _save(fig, path)
        plt.close(fig)
        paths.append(path)
    pair = _map_axes(sweep, rows, axes)
    if pair is not None:
        a, b = pair
        fig, panels = plt.subplots(1, 2, figsize=(11.5, 4.6), layout="constrained")
        for ax, (col, label) in zip(panels, QUANTITIES):
            _map_panel(fig, ax, rows, a, b, col=col, label=label)
        others = [k for k in axes if k not in pair]
        fig.suptitle(f"sweep {sweep.name}: load case {load:g} N" + (f", mean over {', '.join(others)}" if others else ""))
        path = plot_dir / f"map_{_safe(a)}__{_safe(b)}.png"
        _save(fig, path)
        plt.close(fig)
        paths.append(path)
    return paths


def _save(fig: Any, path: Path) -> None:
    from ..files import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")


def _axis_panel(ax: Any, rows: pd.DataFrame, key: str, others: list[str], col: str) -> str:
    """Draw one quantity against ``key``; returns the other axis' key when there is one line per its value."""
    title = ""
    x, ticks = _positions(rows[key])
    y = rows[col].to_numpy(float)
    if not others:
        order = np.argsort(x, kind="stable")
        ax.plot(x[order], y[order], "o-")
    elif len(others) == 1 and rows[others[0]].nunique() <= 10:
        other = others[0]
        for value, group in rows.groupby(other, sort=True):
            gx, _ = _positions(group[key], ticks)
            gy = group[col].to_numpy(float)
            order = np.argsort(gx, kind="stable")
            ax.plot(gx[order], gy[order], "o-", ms=4, label=_fmt(value))
        title = other
    else:
        ax.plot(x, y, "o", ms=3, alpha=0.5, label="runs")
        frame = pd.DataFrame({"x": x, "y": y}).groupby("x")["y"].mean()
        if len(frame) < len(x):      # a line between numbers; a marker per category
            ax.plot(frame.index.to_numpy(), frame.to_numpy(), "-" if ticks is None else "D", color="k",
                    label="mean over the other axes")
        ax.legend(fontsize=7)
    if ticks is not None:
        ax.set_xticks(range(len(ticks)), [_fmt(t) for t in ticks], rotation=20, fontsize=8)
    return title


def _map_panel(fig: Any, ax: Any, rows: pd.DataFrame, a: str, b: str, *, col: str, label: str) -> None:
    """Map of quantity ``col`` (colour bar ``label``) over axes ``a`` (x) and ``b`` (y), mean per pair."""
    mean = rows.groupby([a, b])[col].mean().reset_index()
    xs, ys = np.sort(mean[a].unique().astype(float)), np.sort(mean[b].unique().astype(float))
    if len(mean) == len(xs) * len(ys) and len(xs) > 1 and len(ys) > 1:   # a full grid
        grid = mean.pivot(index=b, columns=a, values=col).reindex(index=ys, columns=xs).to_numpy(float)
        mesh = ax.pcolormesh(xs, ys, grid, shading="nearest", cmap="viridis")
        if len(xs) > 2 and len(ys) > 2 and np.isfinite(grid).all() and np.ptp(grid) > 0:
            cs = ax.contour(xs, ys, grid, levels=6, colors="white", linewidths=0.7)
            ax.clabel(cs, fontsize=7, fmt="%.3g")
        ax.plot(*np.meshgrid(xs, ys), "k.", ms=2)
    else:
        x, y, z = (mean[c].to_numpy(float) for c in (a, b, col))
        mesh = None
        if len(x) >= 4 and np.ptp(x) > 0 and np.ptp(y) > 0:
            try:
                mesh = ax.tricontourf(x, y, z, levels=12, cmap="viridis")
            except (ValueError, RuntimeError):   # degenerate triangulation
                mesh = None
        pts = ax.scatter(x, y, c=z, cmap="viridis", edgecolors="k", linewidths=0.4, s=18)
        mesh = mesh or pts
    fig.colorbar(mesh, ax=ax, label=label)
    ax.set_xlabel(a)
    ax.set_ylabel(b)


def _map_axes(sweep: Sweep, rows: pd.DataFrame, axes: list[str]) -> tuple[str, str] | None:
    if sweep.spec.plots.map_axes is not None:
        a, b = sweep.spec.plots.map_axes
        return (a, b) if a in axes and b in axes and a != b and _numeric(rows[a]) and _numeric(rows[b]) else None
    numeric = [k for k in axes if _numeric(rows[k])]
    return (numeric[0], numeric[1]) if len(numeric) >= 2 else None


def _positions(series: pd.Series, ticks: list | None = None) -> tuple[np.ndarray, list | None]:
    """Numeric axes as they are; a categorical axis as 0, 1, 2... with its values as tick labels."""
    if ticks is None and _numeric(series):
        return series.to_numpy(float), None
    ticks = ticks if ticks is not None else sorted(series.unique(), key=str)
    index = {v: i for i, v in enumerate(ticks)}
    return np.array([index[v] for v in series], dtype=float), ticks


def _numeric(series: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(series) and not pd.api.types.is_bool_dtype(series)


def _axis_column(values: list[Any], column: pd.Series) -> pd.Series:
    """Numbers as floats, strings as strings, anything else (lists, mappings, mixed) as JSON text."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return column.astype(float)
    if all(isinstance(v, str) for v in values):
        return column.astype(str)
    return column.map(lambda v: json.dumps(v, sort_keys=True, separators=(",", ":"))).astype(str)


def _num(value: Any) -> float:
    return math.nan if value is None else float(value)


def _fmt(value: Any) -> str:
    return f"{value:g}" if isinstance(value, (float, np.floating)) else str(value)


def _safe(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", key).strip("_")
