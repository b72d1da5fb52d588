"""Coupling algorithms on a 3 h feedback scenario (default ``wzl_500rpm_scaled_uh``: the measured
curve scaled by Steinert's load dependence): wall time, exchanges and mechanical solves each
algorithm needs for 0.01 um on the warm displacement and 0.01 K on the sensors (against the
Richardson limit of UH 5..40), and the cost of ``iterative`` against ``uh`` with the same
exchanges. In-process backend, one core. The last stdout line is one JSON object.

    python benchmarks/coupling_algorithms.py [SCENARIO.yaml]
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from ballscrew_cosim.convergence import convergence_study, format_table  # noqa: E402
from ballscrew_cosim.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "scenarios" / "wzl_500rpm_scaled_uh.yaml"
    scenario = load_scenario(path)
    exchanges = [5, 10, 20, 40]
    convergence_study(scenario, [2, 3, 4])  # warm-up: compiled kernels, mechanical configurations
    study = convergence_study(scenario, exchanges)
    print(format_table(study))
    runs = study["runs"]
    by = {(r["algorithm"], r["exchanges"]): r for r in runs}
    reach = {}
    for name, n in study["exchanges_needed"].items():
        r = by.get((name, n)) if n is not None else None
        reach[name] = None if r is None else {"exchanges": n, "mechanical_solves": r["mechanical_solves"],
                                              "wall_time_s": round(r["wall_time_s"], 3)}
    ratios = {}
    for n in exchanges:
        it, uh = by[("iterative", n)], by[("uh", n)]
        ratios[n] = {"wall_ratio": round(it["wall_time_s"] / uh["wall_time_s"], 3),
                     "max_iterations_per_interval": max(it["stats"]["iterations"]),
                     "mechanical_solves_ratio": round(it["mechanical_solves"] / uh["mechanical_solves"], 3)}
    two = [v["wall_ratio"] for v in ratios.values() if v["max_iterations_per_interval"] <= 2]
    print(json.dumps({"benchmark": "coupling_algorithms", "scenario": scenario.name,
                      "tolerance_um": study["tolerance_um"], "tolerance_K": study["tolerance_K"],
                      "to_reach_tolerance": reach, "iterative_vs_uh": ratios,
                      "iterative_2_iterations_max_wall_ratio": max(two) if two else None,
                      "nuh_error": {k: round(v["nuh_error"], 6) for k, v in study["quantities"].items()
                                    if k.startswith("displacement") or k in ("preload_warm_N", "T1_degC", "T2_degC")}}))


if __name__ == "__main__":
    main()
