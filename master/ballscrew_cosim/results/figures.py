"""Figures of a run drawn from its data (timeseries, exchanges, summary), for ``report.html`` and
the plotting methods of :class:`~ballscrew_cosim.results.run_result.RunResult`.

Each returns a :class:`matplotlib.figure.Figure` made without pyplot: no backend is chosen or
changed (a notebook keeps its inline backend) and nothing is kept open. A curve of more than
:data:`MAX_PLOT_POINTS` points is thinned evenly.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from ballscrew_rig.vocabulary import SENSOR_GROUPS


MAX_PLOT_POINTS = 1500
"""Points per curve drawn (longer series are thinned evenly): keeps the report page small."""


def _figure(figsize: tuple[float, float]) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def _thin(df: Any) -> Any:
    step = max(1, math.ceil(len(df) / MAX_PLOT_POINTS))
    return df.iloc[::step]


def sensors_figure(ts: Any) -> Any:
    """The sensors T1-T18 over time [degC], in the panels of :data:`SENSOR_GROUPS`."""
    df = _thin(ts)
    fig = _figure((11, 6.4))
    axes = fig.subplots(2, 2, sharex=True)
    for ax, (title, names) in zip(axes.flat, SENSOR_GROUPS):
        for name in names:
            if f"{name}_degC" in df:
                ax.plot(df["time_s"] / 3600.0, df[f"{name}_degC"], lw=1.2, label=name)
        ax.set_title(title, fontsize="medium")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="x-small", ncol=2)
    for ax in axes[1]:
        ax.set_xlabel("time [h]")
    for ax in axes[:, 0]:
        ax.set_ylabel("temperature [degC]")
    fig.suptitle("Sensors over time (cf. thesis Fig. 32)")
    return fig


def displacement_figure(summary: dict[str, Any]) -> Any:
    """Displacement against load [um], cold and warm, the sensor's reading and the band when there is one."""
    cases = sorted(summary["load_cases"], key=lambda c: c["axial_load_N"])
    loads = np.array([c["axial_load_N"] for c in cases], dtype=float)
    fig = _figure((8, 4.5))
    ax = fig.subplots()
    uncertainty = summary.get("uncertainty") or {}
    draw_band = uncertainty.get("band_meaningful", True)  # a band its warnings call meaningless is not drawn
    sensor_differs = summary.get("displacement_sensor") != "thread_at_test_nut"
    for which, marker in (("cold", "o"), ("warm", "s")):
        line, = ax.plot(loads, [c[f"displacement_{which}_um"] for c in cases], f"{marker}-",
                        label=f"{which} (test nut to the thread next to it)")
        if sensor_differs and all(f"sensor_displacement_{which}_um" in c for c in cases):
            ax.plot(loads, [c[f"sensor_displacement_{which}_um"] for c in cases], f"{marker}--", mfc="none",
                    color=line.get_color(), label=f"{which}, the rig's displacement sensor reads")
        if draw_band and all(f"displacement_{which}_um_band" in c for c in cases):
            band = np.array([c[f"displacement_{which}_um_band"] for c in cases], dtype=float)
            sigma = uncertainty.get("sigma", "")
            ax.fill_between(loads, band[:, 0], band[:, 1], color=line.get_color(), alpha=0.25, lw=0,
                            label=f"{which} band (+/- {sigma} sigma)")
    ax.set_xlabel("axial load on the test nut [N]")
    ax.set_ylabel("displacement [um]")
    ax.set_title("Displacement against load, cold and warm (cf. thesis Fig. 48)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def energy_figure(ts: Any) -> Any:
    """Stored energy against heat in minus heat out [kJ], and the relative energy-balance error, over time."""
    df = _thin(ts)
    t = df["time_s"] / 3600.0
    fig = _figure((11, 3.6))
    ax, ax2 = fig.subplots(1, 2)
    ax.plot(t, df["stored_energy_J"] / 1e3, label="stored")
    ax.plot(t, (df["heat_in_J"] - df["heat_out_J"]) / 1e3, "--", label="heat in - heat out")
    ax.set_xlabel("time [h]")
    ax.set_ylabel("energy [kJ]")
    ax.legend()
    ax.grid(alpha=0.3)
    ax2.plot(t, df["energy_balance_rel"])
    ax2.set_xlabel("time [h]")
    ax2.set_ylabel("relative energy-balance error [-]")
    ax2.grid(alpha=0.3)
    fig.suptitle("Energy balance")
    return fig


def friction_figure(ts: Any, exchanges: Any) -> Any:
    """The nut friction torque fed to the thermal model and the mechanical model's at the exchanges [N m]."""
    df = _thin(ts)
    fig = _figure((8, 4))
    ax = fig.subplots()
    ax.plot(df["time_s"] / 3600.0, df["nut_friction_torque_Nm"], lw=0.8, label="torque fed to the thermal model")
    ax.plot(exchanges["time_s"] / 3600.0, exchanges["mechanical_friction_torque_Nm"], "o", ms=3,
            label="mechanical model at the exchanges")
    ax.set_xlabel("time [h]")
    ax.set_ylabel("nut friction torque [N m]")
    ax.set_title("Nut friction torque")
    ax.legend()
    ax.grid(alpha=0.3)
    return fig
