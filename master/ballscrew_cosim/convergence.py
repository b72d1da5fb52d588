"""``ballscrew convergence``: a scenario with refined exchange steps, and the iterative and adaptive
algorithms, against the exchange step.

For each quantity (warm displacement per load, warm preload, final sensors) and each UH refinement
N: the value; from the three finest N (ratio r): the observed order
p = log(|q_1 - q_2| / |q_2 - q_3|) / log r and the Richardson-extrapolated limit
q_inf = q_3 + (q_3 - q_2) / (r^p - 1) (p limited to 0.5..4; with a vanishing difference the finest
value is the limit). Then for each algorithm the exchanges it needs so that every displacement is
within ``--tolerance-um`` and every sensor within ``--tolerance-K`` of the limit; none when a
displacement or sensor has three finest values that turn back (``limit_unreliable``): then the
steps are not yet in the asymptotic range (on a 3 h feedback scenario, UH 5..40 against UH at 1 s
exchanges: the extrapolated limit 0.017 um / 0.16 K off, benchmarks/README.md).
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

from ballscrew_rig.units import KELVIN_OFFSET_K
from ballscrew_rig.vocabulary import Backend

from .coupling.algorithms import Adaptive, FixedSteps, Iterative
from .coupling.master import run_coupling
from .coupling.sides import INPROCESS, make_sides
from .run import default_output_folder

AMBIENT_SENSORS = ("T11", "T12")


def quantities(result) -> dict[str, float]:
    """Warm displacement per load [um], warm preload [N], final sensors [degC] of one run."""
    q = {f"displacement_warm_um@{lc.axial_load_N:g}N": lc.warm.displacement_m * 1e6 for lc in result.load_cases}
    q["preload_warm_N"] = result.friction_warm.preload_force_N
    for name, value in result.final_thermal_outputs.items():
        if name.startswith("T") and name[1:].isdigit() and name not in AMBIENT_SENSORS:
            q[f"{name}_degC"] = value - KELVIN_OFFSET_K
    return q


def run_one(scenario, algorithm, backend: Backend) -> dict[str, Any]:
    thermal, mechanical, _ = make_sides(scenario, backend)
    start = time.perf_counter()
    try:
        result = run_coupling(scenario, thermal, mechanical, algorithm=algorithm)
    finally:
        thermal.close()
        mechanical.close()
    return {"algorithm": algorithm.name, "exchanges": result.exchange_steps,
            "mechanical_solves": result.mechanical_solves, "wall_time_s": time.perf_counter() - start,
            "stats": result.extras["algorithm_stats"], "values": quantities(result)}


def richardson(values: list[float], ratio: float) -> tuple[float | None, float]:
    """(observed order or None, extrapolated limit) from three values at steps h, h/r, h/r^2."""
    q1, q2, q3 = values[-3:]
    d12, d23 = q1 - q2, q2 - q3
    if abs(d23) < 1e-14 * max(1.0, abs(q3)) or d12 * d23 <= 0:
        return None, q3
    p = math.log(abs(d12) / abs(d23)) / math.log(ratio)
    p_used = min(max(p, 0.5), 4.0)
    return p, q3 - d23 / (ratio ** p_used - 1.0)   # q3 + (q3 - q2) / (r^p - 1): beyond the finest value


def within(values: dict[str, float], limit: dict[str, float], tol_um: float, tol_K: float) -> bool:
    for key, v in values.items():
        tol = tol_um if "_um" in key else tol_K if key.endswith("_degC") else None
        if tol is not None and abs(v - limit[key]) > tol:
            return False
    return True


def convergence_study(scenario, exchanges: list[int], backend: Backend = INPROCESS, tol_um: float = 0.01,
                      tol_K: float = 0.01) -> dict[str, Any]:
    """Run UH at each of ``exchanges``, iterative at each, NUH, and adaptive with the tolerances."""
    exchanges = sorted(set(exchanges))
    if len(exchanges) < 3:
        raise ValueError("at least three exchange counts are needed for an observed order")
    it = scenario.coupling.iteration
    runs = [run_one(scenario, FixedSteps("nuh", 1), backend)]
    runs += [run_one(scenario, FixedSteps("uh", n), backend) for n in exchanges]
    runs += [run_one(scenario, Iterative(n, it.torque_tolerance_Nm, it.temperature_tolerance_K, it.max_iterations),
                     backend) for n in exchanges]
    inc = scenario.thermal.time_increment_s
    runs.append(run_one(scenario, Adaptive(scenario.duration_s / exchanges[0], 2 * inc, scenario.duration_s,
                                           tol_um * 1e-6, 1e3, tol_K), backend))
    uh = [r for r in runs if r["algorithm"] == "uh"]
    ratio = exchanges[-1] / exchanges[-2]
    table: dict[str, dict[str, Any]] = {}
    for key in uh[0]["values"]:
        order, limit = richardson([r["values"][key] for r in uh], ratio)
        table[key] = {"uh": {r["exchanges"]: r["values"][key] for r in uh}, "observed_order": order,
                      "richardson": limit, "nuh_error": runs[0]["values"][key] - limit}
    limit = {k: v["richardson"] for k, v in table.items()}
    # a checked quantity whose three finest UH values turn back (no observed order, and not
    # converged): its "limit" is only the finest value, which the finest run meets by construction,
    # so no algorithm can be said to reach the tolerance from these runs
    unreliable = [key for key, row in table.items() if _checked(key) and not _monotone(list(row["uh"].values()))]
    needed = {}
    for name in ("uh", "iterative", "adaptive", "nuh"):
        ok = [r for r in runs if r["algorithm"] == name and within(r["values"], limit, tol_um, tol_K)]
        needed[name] = None if unreliable else min((r["exchanges"] for r in ok), default=None)
    return {"scenario": scenario.name, "exchanges": exchanges, "tolerance_um": tol_um, "tolerance_K": tol_K,
            "quantities": table, "exchanges_needed": needed, "limit_unreliable": unreliable, "runs": runs}


def _checked(key: str) -> bool:
    """A quantity the tolerances apply to (displacements [um], sensors [degC])."""
    return "_um" in key or key.endswith("_degC")


def _monotone(values: list[float]) -> bool:
    """The three finest values approach one limit: their differences keep one sign, or the last vanishes."""
    q1, q2, q3 = values[-3:]
    return abs(q2 - q3) < 1e-14 * max(1.0, abs(q3)) or (q1 - q2) * (q2 - q3) > 0


def format_table(study: dict[str, Any]) -> str:
    ex = study["exchanges"]
    head = f"{'quantity':<28}" + "".join(f"{'UH ' + str(n):>12}" for n in ex) + f"{'order':>8}{'Richardson':>13}{'NUH err':>11}"
    lines = [head]
    for key, row in study["quantities"].items():
        order = "-" if row["observed_order"] is None else f"{row['observed_order']:.2f}"
        lines.append(f"{key:<28}" + "".join(f"{row['uh'][n]:>12.5f}" for n in ex)
                     + f"{order:>8}{row['richardson']:>13.5f}{row['nuh_error']:>11.5f}")
    if study.get("limit_unreliable"):
        lines.append("no limit: the three finest UH runs turn back for " + ", ".join(study["limit_unreliable"])
                     + f"; the exchanges needed are unknown: refine further (more exchanges than {ex[-1]})")
    else:
        lines.append(f"exchanges needed for {study['tolerance_um']:g} um / {study['tolerance_K']:g} K: "
                     + ", ".join(f"{k} {v if v is not None else '>' + str(ex[-1])}"
                                 for k, v in study["exchanges_needed"].items()))
    for r in study["runs"]:
        lines.append(f"  {r['algorithm']:<10} exchanges {r['exchanges']:>5}  mechanical solves {r['mechanical_solves']:>5}  "
                     f"wall {r['wall_time_s']:.1f} s")
    return "\n".join(lines)


def write_study(study: dict[str, Any], out_dir: Path) -> dict[str, Path]:
    """convergence.json and convergence.png (error against the exchange step, log-log)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = out_dir / "convergence.json"
    json_path.write_text(json.dumps(study, indent=2, default=str) + "\n", encoding="utf-8")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    duration = None
    for key, row in study["quantities"].items():
        if not (key.startswith("displacement") or key in ("T1_degC", "T2_degC", "preload_warm_N")):
            continue
        ns = sorted(row["uh"])
        errs = [abs(row["uh"][n] - row["richardson"]) for n in ns]
        ax.loglog(ns, [max(e, 1e-12) for e in errs], "o-", label=key)
    ax.set_xlabel("UH exchange steps N (exchange step = duration / N)")
    ax.set_ylabel("|value - Richardson limit| (um, N, degC)")
    ax.set_title(f"{study['scenario']}: coupling error of UH")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    png = out_dir / "convergence.png"
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
    del duration
    return {"json": json_path, "png": png}


def default_study_folder(scenario_name: str) -> Path:
    """``results/<scenario name>_convergence``: beside the run's default folder ``results/<name>``,
    not inside it (a folder inside made a later ``ballscrew run`` refuse the run's folder)."""
    run_folder = default_output_folder(scenario_name)
    return run_folder.with_name(f"{run_folder.name}_convergence")
