"""Sweep throughput: 16 short runs (30 min of operation each) on a LocalCluster of 1 and of 2 workers.

Each worker is warmed first by one tiny run (imports, compiled thermal kernels loaded from the
numba cache), as a long sweep amortises that; then the 16 runs are timed from submission to the
table written (plots off: they are a fixed cost per sweep, about 1-2 s, in the client), best of
``--repeats`` sweeps into fresh folders (no run reused).
``efficiency_2`` = (rate with 2 workers / rate with 1) / 2. ``run_ceiling_2`` is the mean wall time
of a run on its worker with 1 worker over that with 2 (two runs side by side slow each other down on
this machine, scheduler or not); ``efficiency_2_of_ceiling`` is the part the sweep machinery keeps of
that. Cluster start-up and the warm-up are printed separately. The machine's own two-process
efficiency (a pure-Python loop alone and two at once) is measured before and after: on this shared
machine it tells whether the figure is ours or another engineer's job. The last stdout line is one
JSON object.

    python benchmarks/sweep.py [--repeats 2] [--duration-s 1800]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from ballscrew_cosim.blas_threads import BLAS_THREAD_VARIABLES  # noqa: E402 - no NumPy in it

for _var in BLAS_THREAD_VARIABLES:
    os.environ.setdefault(_var, "1")

import yaml  # noqa: E402

from ballscrew_rig import default_rig_path  # noqa: E402

SPEEDS = [250, 500, 1000, 1500]
AMBIENTS = [15, 20, 25, 30]


def write_files(folder: Path, duration_s: float) -> Path:
    base = {
        "name": "bench_base", "rig": str(default_rig_path()), "duration_s": duration_s, "ambient_degC": 20.0,
        "operating_cycle": {"travel_length_mm": 300, "max_speed_rpm": 500, "acceleration_rpm_s": 3000,
                            "dwell_s": 0.5},
        "thermal": {"time_increment_s": 1.0, "parameters": "calibrated"},
        "coupling": {"method": "nuh"},
        "load_cases": {"axial_loads_N": [1000, 6000]},
        "outputs": {"record_every_s": 10, "plots": False},
    }
    (folder / "base.yaml").write_text(yaml.safe_dump(base, sort_keys=False), encoding="utf-8")
    sweep = {"name": "bench16", "base": "base.yaml",
             "grid": {"operating_cycle.max_speed_rpm": SPEEDS, "ambient_degC": AMBIENTS},
             "plots": {"enabled": False}}
    (folder / "bench16.yaml").write_text(yaml.safe_dump(sweep, sort_keys=False), encoding="utf-8")
    warm = {"name": "bench_warm", "base": "base.yaml", "fixed": {"duration_s": 60},
            "grid": {"ambient_degC": [21.0]}, "plots": {"enabled": False}}
    (folder / "warm.yaml").write_text(yaml.safe_dump(warm, sort_keys=False), encoding="utf-8")
    return folder / "bench16.yaml"


def warm_worker(scenario_text: str, rig_text: str) -> float:
    from ballscrew_cosim.sweep.run import execute_run

    t0 = time.perf_counter()
    out = execute_run("warmup", scenario_text, rig_text, "inprocess")
    assert out["status"] == "ok", out["message"]
    return time.perf_counter() - t0


def measure(n_workers: int, folder: Path, repeats: int) -> dict:
    from ballscrew_cosim.calibration.dask_cluster import dask_client
    from ballscrew_cosim.sweep.run import run_sweep
    from ballscrew_cosim.sweep.config import load_sweep

    sweep = load_sweep(folder / "bench16.yaml")
    warm = load_sweep(folder / "warm.yaml").runs[0]
    t0 = time.perf_counter()
    with dask_client(None, n_workers) as client:
        client.wait_for_workers(n_workers)
        t_start = time.perf_counter() - t0
        warm_s = client.run(warm_worker, warm.scenario_text, warm.rig_text)
        best, run_walls = float("inf"), []
        for i in range(repeats):
            t1 = time.perf_counter()
            res = run_sweep(sweep, folder / f"out_{n_workers}_{i}", client=client, progress=False)
            wall = time.perf_counter() - t1
            assert res["ok"] == len(sweep.runs) and res["ran"] == len(sweep.runs), res
            best = min(best, wall)
            summaries = [json.loads((folder / f"out_{n_workers}_{i}" / "runs" / r.run_id / "summary.json").read_text())
                         for r in sweep.runs]
            run_walls.append(sum(s["wall_time_s"] for s in summaries) / len(summaries))
            print(f"workers {n_workers} repeat {i}: {wall:.2f} s for {len(sweep.runs)} runs "
                  f"(mean run {run_walls[-1]:.3f} s on its worker)", flush=True)
    print(f"workers {n_workers}: cluster start {t_start:.1f} s, warm-up per worker "
          f"{', '.join(f'{v:.1f}' for v in warm_s.values())} s", flush=True)
    return {"wall_s": best, "runs_per_min": 60.0 * len(sweep.runs) / best, "mean_run_s": min(run_walls)}


def _spin(_: int) -> float:
    t0, x = time.perf_counter(), 0
    for i in range(6_000_000):
        x += i * i % 7
    return time.perf_counter() - t0


def machine_efficiency_2() -> float:
    """What 2 processes get from this machine right now: a pure-Python loop alone and two at once
    (1.0: two free cores; about 0.5: one core's worth, e.g. another engineer's job running)."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(1) as pool:
        alone = min(pool.map(_spin, [0, 1]))
    with ProcessPoolExecutor(2) as pool:
        both = max(pool.map(_spin, [0, 1]))
    return alone / both


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--duration-s", type=float, default=1800.0, help="simulated time of each run [s]")
    args = ap.parse_args()
    load_before = os.getloadavg()
    print(f"cpus {os.cpu_count()}, load average before {load_before[0]:.2f} {load_before[1]:.2f} "
          f"{load_before[2]:.2f}", flush=True)
    machine_before = machine_efficiency_2()
    print(f"machine: two pure-Python processes at once get {machine_before:.2f} of two cores", flush=True)
    with tempfile.TemporaryDirectory(prefix="ballscrew_bench_sweep_") as tmp:
        folder = Path(tmp)
        write_files(folder, args.duration_s)
        one = measure(1, folder, args.repeats)
        two = measure(2, folder, args.repeats)
    time.sleep(5)                     # the clusters' worker processes are gone before the check
    load_after = os.getloadavg()
    machine_after = machine_efficiency_2()
    speedup = two["runs_per_min"] / one["runs_per_min"]
    print(f"load average after {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}", flush=True)
    print(json.dumps({
        "runs": len(SPEEDS) * len(AMBIENTS), "duration_s": args.duration_s,
        "runs_per_min_1": round(one["runs_per_min"], 1), "runs_per_min_2": round(two["runs_per_min"], 1),
        "speedup_2": round(speedup, 3), "efficiency_2": round(speedup / 2, 3),
        "wall_s_1": round(one["wall_s"], 2), "wall_s_2": round(two["wall_s"], 2),
        "mean_run_s_1": round(one["mean_run_s"], 3), "mean_run_s_2": round(two["mean_run_s"], 3),
        # a run's own wall time on its worker, alone (1 worker) over two at once (2 workers): what two
        # runs side by side on this machine allow, with no scheduler involved; the Dask share is the rest
        "run_ceiling_2": round(one["mean_run_s"] / two["mean_run_s"], 3),
        "efficiency_2_of_ceiling": round(speedup / 2 / (one["mean_run_s"] / two["mean_run_s"]), 3),
        "load_before": round(load_before[0], 2), "load_after": round(load_after[0], 2),
        "machine_efficiency_2_before": round(machine_before, 3), "machine_efficiency_2_after": round(machine_after, 3),
    }))


if __name__ == "__main__":
    sys.exit(main())
