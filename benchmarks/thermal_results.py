"""Thermal model results: 500 and 1000 rpm, 3 h, calibrated parameters (thesis Tables 6, 7).

Prints the final T1, T6, T9, T15, T17 [degC] and saves
docs/img/thermal_sensors.png (sensors against time, like thesis Fig. 32) and
docs/img/thermal_axis.png (spindle and nut temperatures along the axis at the end, like Fig. 49).
The LAST line is JSON {rpm: {sensor: degC}}.
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from thermal_3h import run  # noqa: E402

SHOWN = ("T1", "T6", "T9", "T15", "T17")
IMG = Path(__file__).resolve().parents[1] / "docs" / "img"


def main() -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    results, runs = {}, {}
    for rpm in (500.0, 1000.0):
        model, log, wall, steps, _ = run(rpm, 10800.0, 1, record_every_s=60.0)
        runs[rpm] = (model, log)
        results[int(rpm)] = {k: round(float(log[k].iloc[-1]) - 273.15, 3) for k in SHOWN}
        print(f"{rpm:.0f} rpm: " + ", ".join(f"{k} {v:.2f} degC" for k, v in results[int(rpm)].items())
              + f"  (wall {wall:.2f} s, energy balance {log['energy_balance_rel'].iloc[-1]:.1e})")

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, (rpm, (model, log)) in zip(axes, runs.items()):
        for k in SHOWN:
            ax.plot(log["time_s"] / 3600.0, log[k] - 273.15, label=k)
        ax.set_title(f"{rpm:.0f} rpm, calibrated parameters")
        ax.set_xlabel("time [h]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("temperature [degC]")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(IMG / "thermal_sensors.png", dpi=120)

    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    for ax, (rpm, (model, log)) in zip(axes, runs.items()):
        rig = model.rig
        nodes, t = model.node_temperatures("spindle")
        r_thread = rig.spindle.section("thread").outer_diameter_m / 2
        outer = np.isclose(nodes[:, 0], np.where(nodes[:, 1] < rig.spindle.section("thread").z_start_m, 0.015,
                                                 np.where(nodes[:, 1] > rig.spindle.section("thread").z_end_m,
                                                          0.015, r_thread)))
        axis = np.isclose(nodes[:, 0], 0.0)
        order = np.argsort(nodes[outer, 1])
        ax.plot(nodes[outer, 1][order], t[outer][order] - 273.15, label="spindle surface")
        order = np.argsort(nodes[axis, 1])
        ax.plot(nodes[axis, 1][order], t[axis][order] - 273.15, "--", label="spindle axis")
        position = model._inputs.nut_position_m
        for name in ("test_nut", "counter_nut", "support_nut"):
            nn, tn = model.node_temperatures(name)
            nut = getattr(rig.nuts, name)
            bore = np.isclose(nn[:, 0], nut.inner_diameter_m / 2)
            o = np.argsort(nn[bore, 1])
            ax.plot(position + nut.center_offset_m + nn[bore, 1][o], tn[bore][o] - 273.15, lw=2.5,
                    label=f"{name.replace('_', ' ')} bore")
        tr = rig.spindle.travel_region
        ax.axvspan(tr.z_start_m, tr.z_end_m, color="0.9", zorder=0)
        ax.set_title(f"{rpm:.0f} rpm after 3 h (grey: nut travel region; motor side z = 0)")
        ax.set_ylabel("temperature [degC]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=3)
    axes[-1].set_xlabel("z along the spindle [m]")
    fig.tight_layout()
    fig.savefig(IMG / "thermal_axis.png", dpi=120)
    print(json.dumps(results))


if __name__ == "__main__":
    main()
