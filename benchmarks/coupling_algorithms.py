"""Coupling algorithms on a 3 h feedback scenario (default ``wzl_500rpm_scaled_uh``: the measured
curve scaled by Steinert's load dependence): wall time, exchanges and mechanical solves each
algorithm needs for 0.01 um on the warm displacement and 0.01 K on the sensors, and the cost of
``iterative`` against ``uh`` with the same exchanges. In-process backend, one core.

Two references: the Richardson limit of UH 5..40 (what ``ballscrew convergence`` reports), and
the coupled solution itself, UH with an exchange every thermal time step's worth of
``REFERENCE_EXCHANGE_S`` (10,800 exchanges for 3 h): ``to_reach_tolerance`` is against the
latter, ``to_reach_richardson`` against the former, and ``richardson_error`` says how far the
extrapolated limit is from the fine solution. The last stdout line is one JSON object.

    python benchmarks/coupling_algorithms.py [SCENARIO.yaml]
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from ballscrew_cosim.blas_threads import BLAS_THREAD_VARIABLES  # noqa: E402 - no NumPy in it

for _var in BLAS_THREAD_VARIABLES:
    os.environ.setdefault(_var, "1")

from ballscrew_cosim.convergence import convergence_study, format_table, run_one, within
from ballscrew_cosim.coupling.algorithms import FixedSteps
from ballscrew_cosim.coupling.sides import INPROCESS
from ballscrew_cosim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
REFERENCE_EXCHANGE_S = 1.0
"""Exchange step of the reference solution [s] (benchmarks/fine_coupling.py's)."""


def _needed(runs: list[dict], reference: dict[str, float], tol_um: float, tol_K: float) -> dict:
    """Per algorithm: exchanges, solves and wall time of its cheapest run within the tolerances of ``reference``."""
    reach = {}
    for name in ("uh", "iterative", "adaptive", "nuh"):
        ok = [r for r in runs if r["algorithm"] == name and within(r["values"], reference, tol_um, tol_K)]
        best = min(ok, key=lambda r: r["exchanges"], default=None)
        reach[name] = None if best is None else {"exchanges": best["exchanges"], "mechanical_solves": best["mechanical_solves"],
                                                 "wall_time_s": round(best["wall_time_s"], 3)}
    return reach


def _largest_errors(run: dict, reference: dict[str, float]) -> dict[str, float]:
    """Largest |error| of a run's displacements [um] and sensors [K] against ``reference``."""
    um = [abs(v - reference[k]) for k, v in run["values"].items() if "_um" in k]
    K = [abs(v - reference[k]) for k, v in run["values"].items() if k.endswith("_degC")]
    return {"um": round(max(um), 6), "K": round(max(K), 6)}


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "scenarios" / "wzl_500rpm_scaled_uh.yaml"
    scenario = load_scenario(path)
    exchanges = [5, 10, 20, 40]
    convergence_study(scenario, [2, 3, 4])  # warm-up: compiled kernels, mechanical configurations
    study = convergence_study(scenario, exchanges)
    print(format_table(study))
    runs = study["runs"]
    by = {(r["algorithm"], r["exchanges"]): r for r in runs}
    fine = run_one(scenario, FixedSteps("uh", round(scenario.duration_s / REFERENCE_EXCHANGE_S)), INPROCESS)
    reference = fine["values"]
    richardson = {k: v["richardson"] for k, v in study["quantities"].items()}
    tol_um, tol_K = study["tolerance_um"], study["tolerance_K"]
    reach = _needed(runs, reference, tol_um, tol_K)
    reach_richardson = _needed(runs, richardson, tol_um, tol_K)
    errors = {f"{r['algorithm']}@{r['exchanges']}": _largest_errors(r, reference) for r in runs}
    ratios = {}
    for n in exchanges:
        it, uh = by[("iterative", n)], by[("uh", n)]
        ratios[n] = {"wall_ratio": round(it["wall_time_s"] / uh["wall_time_s"], 3),
                     "max_iterations_per_interval": max(it["stats"]["iterations"]),
                     "mechanical_solves_ratio": round(it["mechanical_solves"] / uh["mechanical_solves"], 3)}
    two = [v["wall_ratio"] for v in ratios.values() if v["max_iterations_per_interval"] <= 2]
    print(json.dumps({"benchmark": "coupling_algorithms", "scenario": scenario.name,
                      "tolerance_um": study["tolerance_um"], "tolerance_K": study["tolerance_K"],
                      "reference": {"exchanges": fine["exchanges"], "mechanical_solves": fine["mechanical_solves"],
                                    "wall_time_s": round(fine["wall_time_s"], 2)},
                      "to_reach_tolerance": reach, "to_reach_richardson": reach_richardson,
                      "richardson_error": _largest_errors({"values": richardson}, reference),
                      "errors_against_reference": errors, "iterative_vs_uh": ratios,
                      "iterative_2_iterations_max_wall_ratio": max(two) if two else None,
                      "nuh_error": {k: round(v["nuh_error"], 6) for k, v in study["quantities"].items()
                                    if k.startswith("displacement") or k in ("preload_warm_N", "T1_degC", "T2_degC")}}))


if __name__ == "__main__":
    main()
