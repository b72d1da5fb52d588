"""Benchmark: a thesis-size nut calibration (issue 6, DESIGN.md "Numbers to reach").

``scenarios/calibration_nuts.yaml``: 6 parameters, the Eq. 51 swarm (20 particles), 100
iterations, 500 rpm (6 s increment) and 1000 rpm (4 s increment) for 3 h each, real thermal model,
on a LocalCluster. It is also the twin experiment of the nut stage: the logs are made by the model
with the thesis' calibrated values (Table 7) plus 0.1 K noise, a 0.3 K ambient drift and sensor
offsets; the swarm starts from the literature values; the report compares recovered with truth
and gives each parameter's tolerance from the identifiability analysis.

The speedup figure is timed on a shorter run (``--speedup-iterations``, default 4) with 1 and
with 2 workers, from the end of the first iteration (which includes the per-worker build of the
model's network, cached afterwards) to the end of the last, so cluster start-up is not counted.

Prints, last, one JSON line: {"parameters", "particles", "iterations", "evaluations", "wall_s",
"workers", "speedup_2_workers"}.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def timed_iterations(cal, workers: int, iterations: int, out: Path) -> float:
    """Seconds from the end of iteration 1 to the end of iteration ``iterations`` with ``workers``."""
    from ballscrew_cosim.calibration.calibrate import calibrate

    stamps = {}

    def stamp(state):
        stamps[state.iteration] = time.perf_counter()

    short = cal.model_copy(update={"pso": cal.pso.model_copy(update={"iterations": iterations})})
    short._base_dir = cal.base_dir
    calibrate(short, out_dir=out, resume=False, executor="dask", workers=workers, on_iteration=stamp,
              report_outputs=False, log=lambda s: None)
    return stamps[iterations] - stamps[1]


def main() -> None:
    from ballscrew_cosim.calibration.config import load_calibration
    from ballscrew_cosim.calibration.twin import run_twin

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--file", default=str(ROOT / "scenarios" / "calibration_nuts.yaml"))
    parser.add_argument("--iterations", type=int, default=100)
    parser.add_argument("--speedup-iterations", type=int, default=4)
    parser.add_argument("--out", default=str(ROOT / "results" / "benchmark_calibration"))
    parser.add_argument("--no-speedup", action="store_true")
    parser.add_argument("--speedup-only", action="store_true", help="only the 1- and 2-worker timing")
    args = parser.parse_args()
    out = Path(args.out)
    cal = load_calibration(args.file)
    if args.speedup_only:
        t1 = timed_iterations(cal, 1, args.speedup_iterations, out / "speedup_1")
        t2 = timed_iterations(cal, 2, args.speedup_iterations, out / "speedup_2")
        print(json.dumps({"t1_s": round(t1, 2), "t2_s": round(t2, 2), "timed_iterations": args.speedup_iterations - 1,
                          "speedup_2_workers": round(t1 / t2, 3)}))
        return
    report = run_twin(Path(args.file), out / "twin", iterations=args.iterations, executor="dask", workers=2)
    speedup = None
    if not args.no_speedup:
        t1 = timed_iterations(cal, 1, args.speedup_iterations, out / "speedup_1")
        t2 = timed_iterations(cal, 2, args.speedup_iterations, out / "speedup_2")
        speedup = t1 / t2
        print(f"speedup run ({args.speedup_iterations - 1} timed iterations): 1 worker {t1:.1f} s, "
              f"2 workers {t2:.1f} s, ratio {speedup:.2f}")
    print(json.dumps({k: report[k] for k in ("truth", "start", "recovered", "relative_error", "tolerance_rel",
                                             "within_tolerance", "best_cost", "start_cost")}, indent=1))
    ident = report["identifiability"]
    print("singular values of J/sigma:", [f"{s:.3g}" for s in ident["singular_values"]])
    c = report["calibration"]
    print(json.dumps({"parameters": len(report["truth"]), "particles": c["particles"], "iterations": c["iterations"],
                      "evaluations": c["evaluations"], "wall_s": round(c["wall_s"], 1), "workers": c["workers"],
                      "speedup_2_workers": None if speedup is None else round(speedup, 3)}))


if __name__ == "__main__":
    main()
