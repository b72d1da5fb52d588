"""Calibration outputs: the index table of thesis Figs. 30/31 as CSV and PNG, cost history, temperatures."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_index_table(table: pd.DataFrame, path: Path) -> Path:
    """CSV with three header rows (parameter set, experiment, index) and one row per sensor."""
    path.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(path, index_label="sensor")
    return path


def read_index_table(path: Path) -> pd.DataFrame:
    return pd.read_csv(path, header=[0, 1, 2], index_col=0)


def plot_index_table(table: pd.DataFrame, path: Path) -> Path:
    """Grouped bars of MSPE, Error %, Error K and R^2 per sensor: literature against calibrated, per experiment."""
    plt = _pyplot()
    kinds = ["MSPE", "Error %", "Error K", "R^2"]
    groups = [c[:2] for c in table.columns if c[2] == "MSPE"]
    sensors = list(table.index)
    fig, axes = plt.subplots(1, len(kinds), figsize=(18, 4.2))
    width = 0.8 / max(1, len(groups))
    x = np.arange(len(sensors))
    for ax, kind in zip(axes, kinds):
        for g, (label, exp) in enumerate(groups):
            values = table[(label, exp, kind)].to_numpy(dtype=float)
            if kind == "R^2":
                values = np.clip(values, -2.0, 1.0)
            ax.bar(x + (g - (len(groups) - 1) / 2) * width, values, width, label=f"{label} {exp}")
        ax.set_xticks(x, sensors)
        ax.set_title(kind + (" (clipped at -2)" if kind == "R^2" else ""))
        ax.grid(axis="y", alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.6)
    axes[0].set_yscale("log")
    mspe_values = np.concatenate([table[(label, exp, "MSPE")].to_numpy(dtype=float) for label, exp in groups])
    positive = mspe_values[np.isfinite(mspe_values) & (mspe_values > 0)]
    if positive.size:
        axes[0].set_ylim(positive.min() / 3.0, positive.max() * 3.0)
    axes[0].legend(fontsize=7)
    fig.suptitle("Performance indices (thesis Eq. 50, 52 on T in K; 53)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_cost_history(history: Sequence[float], path: Path) -> Path:
    """Global best cost (Eq. 49) against iteration, logarithmic."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogy(np.arange(1, len(history) + 1), history, marker=".")
    ax.set_xlabel("iteration")
    ax.set_ylabel("best cost (Eq. 49) [-]")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_temperatures(times_s: np.ndarray, measured: np.ndarray, calculated: Mapping[str, np.ndarray],
                      sensors: Sequence[str], title: str, path: Path) -> Path:
    """Measured (dots) and calculated (lines) temperatures per sensor, like thesis Fig. 32."""
    plt = _pyplot()
    n = len(sensors)
    cols = min(4, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False)
    h = np.asarray(times_s) / 3600.0
    step = max(1, len(h) // 200)
    for j, s in enumerate(sensors):
        ax = axes[j // cols][j % cols]
        ax.plot(h[::step], measured[::step, j], "k.", ms=2, label="measured")
        for label, sim in calculated.items():
            ax.plot(h, sim[:, j], lw=1.2, label=label)
        ax.set_title(s, fontsize=9)
        ax.grid(alpha=0.3)
        if j % cols == 0:
            ax.set_ylabel("T [degC]")
        if j // cols == rows - 1:
            ax.set_xlabel("t [h]")
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
