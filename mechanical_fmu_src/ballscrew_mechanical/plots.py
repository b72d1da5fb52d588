"""Figures of the mechanical model (like thesis Figs. 34-39, 48, 50, 52): ``python -m ballscrew_mechanical.plots DIR``.

Writes ``mechanical_displacement_vs_load.png``, ``mechanical_contact_pressure.png``,
``mechanical_contact_pressure_positions.png`` and ``mechanical_friction_vs_speed.png`` to DIR and
prints the cold displacement table. The thermal fields are synthetic (for the position figure a
spindle warmer over the travel region with a maximum in its middle, the nuts warmer still): the
co-simulation's figures with the thermal model's fields are drawn by ``ballscrew_cosim.plots``.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from ballscrew_rig import default_rig_path, load_rig
from ballscrew_rig.units import RPM_TO_RAD_S

from . import friction
from .model import MechanicalModel
from .options import MechanicalOptions

T0 = 293.15
"""Temperature of the figures' cold state [K] (the rig's assembly temperature, 20 degC)."""


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _displacement_vs_load(plt, model, out: Path) -> dict:
    """Cold and synthetic warm displacement against load (like Fig. 48); the cold table."""
    loads = np.arange(1000.0, 6001.0, 1000.0)
    cold = model.load_sweep(loads)
    table = {"axial_load_N": loads.tolist(), "displacement_cold_um": [r.displacement_m * 1e6 for r in cold],
             "preload_cold_N": [r.preload_force_N for r in cold]}
    nut_warm = {"spindle": T0 + 0.5, "nut": T0 + 2.0, "counternut": T0 + 2.0}
    warm = [model.solve_element_temperatures(nut_warm, F) for F in loads]
    table["displacement_warm_um"] = [r.displacement_m * 1e6 for r in warm]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(loads, table["displacement_cold_um"], "o-", label="cold (no thermal delta)")
    ax.plot(loads, table["displacement_warm_um"], "s--", label="nuts +2 K, spindle +0.5 K (synthetic)")
    ax.set_xlabel("axial load on the test nut [N]")
    ax.set_ylabel("displacement test nut - spindle [um]")
    ax.set_title("Test-nut displacement (like thesis Fig. 48)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    _save(fig, out / "mechanical_displacement_vs_load.png")
    return table


def _contact_pressure(plt, model, rig, out: Path) -> None:
    """Contact pressure per ball at three temperature cases (like Fig. 50)."""
    cases = {"equal temperatures": {"spindle": T0, "nut": T0, "counternut": T0},
             "spindle +2 K": {"spindle": T0 + 2, "nut": T0, "counternut": T0},
             "nut +2 K": {"spindle": T0, "nut": T0 + 2, "counternut": T0 + 2}}
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, T in cases.items():
        r = model.solve_element_temperatures(T)
        z = r.balls.axial_position_m * 1e3
        for k in (0, 1):
            sel = r.balls.nut_index == k
            ax.plot(z[sel], r.balls.max_pressure_Pa[sel, 0] / 1e6, ".-", color={"equal temperatures": "C0",
                    "spindle +2 K": "C1", "nut +2 K": "C3"}[name], label=name if k == 0 else None)
    ax.set_xlabel("ball axial position [mm] (test nut | counter nut)")
    ax.set_ylabel("max. pressure ball-screw contact [MPa]")
    ax.set_title(f"Contact pressure per ball, preload {rig.preload.force_N:.0f} N (like Fig. 50)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    _save(fig, out / "mechanical_contact_pressure.png")


def _contact_pressure_positions(plt, model, rig, out: Path) -> None:
    """The nut at start / middle / end of its travel with a synthetic warm field (like Figs. 51, 52)."""
    tr = rig.spindle.travel_region
    zc = model.bodies["spindle"].element_centre_m
    mid = 0.5 * (tr.z_start_m + tr.z_end_m)
    half = 0.5 * (tr.z_end_m - tr.z_start_m)
    spindle_T = T0 + 1.5 * np.clip(1 - ((zc - mid) / half) ** 2, 0, None)
    warm_field = {"spindle": spindle_T, "nut": T0 + 2.5, "counternut": T0 + 2.3}
    lo = tr.z_start_m + rig.nuts.test_nut.length_m / 2
    hi = tr.z_end_m - rig.nuts.counter_nut.center_offset_m - rig.nuts.counter_nut.length_m / 2
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, pos in (("start", lo), ("middle", 0.5 * (lo + hi)), ("end", hi)):
        r = model.solve_element_temperatures(warm_field, nut_position_m=pos)
        idx = np.arange(r.balls.n)
        ax.plot(idx, r.balls.max_pressure_Pa[:, 0] / 1e6, ".-", label=f"{name} (test nut at {pos * 1e3:.0f} mm)")
    ax.set_xlabel("ball number (0-83 test nut, 84-167 counter nut)")
    ax.set_ylabel("max. pressure ball-screw contact [MPa]")
    ax.set_title("Contact pressure at three nut positions, synthetic warm field (like Fig. 52)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    _save(fig, out / "mechanical_contact_pressure_positions.png")


def _friction_vs_speed(plt, model, rig, out: Path) -> dict:
    """Friction torque against speed for the three sources (like Figs. 34-39); the curves."""
    rpm = np.array([0, 10, 25, 50, 100, 250, 500, 750, 1000, 1500, 2000], float)
    r0 = model.solve(None, 0.0)
    r6 = model.solve(None, 6000.0)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(rpm, [rig.stribeck_table.torque_Nm_at(n * RPM_TO_RAD_S) for n in rpm], "k-o",
            label="measured Stribeck table (rig file)")
    curves = {}
    for fm, color in (("steinert", "C0"), ("olaru", "C3")):
        for fp, ls in (("literature", "-"), ("adjusted", "--")):
            for res, lab, mk in ((r0, "0 N", "."), (r6, "6 kN", "^")):
                if fp == "adjusted" and lab == "6 kN":
                    continue
                t = [friction.nut_friction_torque(model, res.balls, n * RPM_TO_RAD_S, res.element_temperatures_K,
                                                  friction_model=fm, friction_parameters=fp)[0] for n in rpm]
                curves[f"{fm} {fp} {lab}"] = t
                ax.plot(rpm, t, ls, marker=mk, color=color, label=f"{fm}, {fp}, {lab}")
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("nut friction torque [N m]")
    ax.set_title("Nut friction torque (like thesis Figs. 34-39)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    _save(fig, out / "mechanical_friction_vs_speed.png")
    return {"friction_rpm": rpm.tolist(), "friction_Nm": curves}


def make_figures(outdir: str | Path) -> dict:
    """Write the four figures to ``outdir``; returns the cold displacement table and the friction curves."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    rig = load_rig(default_rig_path())
    model = MechanicalModel(rig, MechanicalOptions())
    table = _displacement_vs_load(plt, model, out)
    _contact_pressure(plt, model, rig, out)
    _contact_pressure_positions(plt, model, rig, out)
    return table | _friction_vs_speed(plt, model, rig, out)


if __name__ == "__main__":
    t = make_figures(sys.argv[1] if len(sys.argv) > 1 else "docs/img")
    for F, d, w, p in zip(t["axial_load_N"], t["displacement_cold_um"], t["displacement_warm_um"], t["preload_cold_N"]):
        print(f"{F:6.0f} N  cold {d:7.3f} um  warm {w:7.3f} um  preload cold {p:7.1f} N")
    for k, v in t["friction_Nm"].items():
        print(k, [round(x, 3) for x in v])
