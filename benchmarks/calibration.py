"""Benchmark: a thesis-size nut calibration (target: under 200 s on two workers, 1.8x from one).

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
"workers", "speedup_2_workers", "s_per_evaluation", "serial_share", "load_average"}:

- ``s_per_evaluation``: wall seconds per evaluation (one particle, one speed) on 1 worker in the
  speedup run, everything included (task, scheduler, client, checkpoint);
- ``serial_share``: the Karp-Flatt serial fraction of the speedup run, e = (1/S - 1/p) / (1 - 1/p)
  with S the speedup on p = 2 workers (0: perfectly parallel; it also grows when the machine is
  shared, since the two workers then do not get two cores);
- ``load_average``: the 1-minute load average before and after the run (the machine is shared).

``--dask-cpu N``: instead, the CPU milliseconds per particle of N swarms of 20 random parameter
sets on a LocalCluster of 2 workers: in the tasks' threads, in the worker processes altogether
and in the client process (which runs the scheduler too); the workers' excess over the tasks and
the client's share are what Dask costs on the cores the tasks need.

``--fixed-costs N``: instead, the twin calibration's first N iterations on 2 workers with time stamps
from the start of ``calibrate`` (the benchmark's ``wall_s`` starts there): problem built, cluster up,
inputs scattered, each iteration's end, outputs written; and per worker its first task against the
median of its later ones (wall and thread CPU: the difference is that worker's imports, compiled-code
loading and network build).

``--profile N``: instead, the CPU milliseconds per particle (both speeds) of N random parameter sets
in this process, split into model build, the cycle's heat integral, the stepper's compiled loop (the
blocks and their convection refreshes), the stepper's Python around it and the rest (one JSON line).
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def timed_iterations(cal, workers: int, iterations: int, out: Path) -> tuple[float, int]:
    """Seconds from the end of iteration 1 to the end of iteration ``iterations`` with ``workers``,
    and the evaluations (particles x experiments) in that span."""
    from ballscrew_cosim.calibration.thermal.calibrate import calibrate

    stamps = {}

    def stamp(state):
        stamps[state.iteration] = time.perf_counter()

    short = cal.model_copy(update={"pso": cal.pso.model_copy(update={"iterations": iterations})})
    short._base_dir = cal.base_dir
    result = calibrate(short, out_dir=out, resume=False, executor="dask", workers=workers, on_iteration=stamp,
                       report_outputs=False, log=lambda s: None)
    per_iteration = result["particles"] * len(result["experiments"])
    return stamps[iterations] - stamps[1], per_iteration * (iterations - 1)


def karp_flatt(speedup: float, workers: int) -> float:
    """Serial fraction e = (1/S - 1/p) / (1 - 1/p) of a speedup S on p workers (Karp and Flatt 1990)."""
    return (1.0 / speedup - 1.0 / workers) / (1.0 - 1.0 / workers)


def speedup_run(cal, iterations: int, out: Path) -> dict:
    """1- and 2-worker timing of ``iterations`` (the first untimed): t1_s, t2_s, speedup, s/evaluation, serial share."""
    t1, evaluations = timed_iterations(cal, 1, iterations, out / "speedup_1")
    t2, _ = timed_iterations(cal, 2, iterations, out / "speedup_2")
    speedup = t1 / t2
    return {"t1_s": round(t1, 2), "t2_s": round(t2, 2), "timed_iterations": iterations - 1,
            "speedup_2_workers": round(speedup, 3), "s_per_evaluation": round(t1 / evaluations, 4),
            "serial_share": round(karp_flatt(speedup, 2), 3)}


def profile_evaluations(cal, particles: int, seed: int = 1) -> dict:
    """CPU milliseconds per particle (both speeds) of ``particles`` random parameter sets evaluated in
    this process, split into the parts of a task (single-threaded BLAS, as on a worker; CPU time, so
    that other load on a shared machine inflates it less than wall time)."""
    import numpy as np

    import ballscrew_cosim.calibration.thermal.models as models
    import ballscrew_thermal.model as thermal_model
    import ballscrew_thermal.schedule as schedule
    import ballscrew_thermal.simulate as simulate
    import ballscrew_thermal.stepper as stepper
    from ballscrew_cosim.calibration.thermal.calibrate import build_problem

    problem = build_problem(cal)
    params = problem.parameters(np.random.default_rng(seed).random((particles, len(problem.names))))
    for c, t in zip(problem.cases, problem.targets):
        models.evaluate_case(c, params[0], t)                # imports, compiled code, caches
    spent: dict[str, float] = {}

    def timed(owner, name: str, part: str) -> None:
        function = getattr(owner, name)

        def wrapper(*args, **kwargs):
            t0 = time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                spent[part] = spent.get(part, 0.0) + time.process_time() - t0
        setattr(owner, name, wrapper)

    timed(stepper, "run_blocks", "stepper_compiled_loop")
    timed(stepper.ThermalStepper, "run", "stepper")
    timed(thermal_model, "build_system", "model_build")
    timed(simulate, "cycle_plan", "cycle_heat")
    timed(schedule.CycleHeat, "sources_W", "cycle_heat")
    timed(models, "evaluate_case", "total")
    for p in params:
        for c, t in zip(problem.cases, problem.targets):
            models.evaluate_case(c, p, t)
    ms = {k: 1000.0 * v / particles for k, v in spent.items()}
    ms["stepper_python"] = ms.pop("stepper") - ms["stepper_compiled_loop"]
    ms["rest"] = ms["total"] - sum(v for k, v in ms.items() if k != "total")
    return {k: round(v, 1) for k, v in ms.items()}


def _task_cpu(cases, params, targets):
    """A calibration task (one particle, all speeds), and the CPU seconds of the thread that ran it (on the worker)."""
    from ballscrew_cosim.calibration.thermal.models import evaluate_particle

    t0 = time.thread_time()
    return evaluate_particle(cases, params, targets), time.thread_time() - t0


def _process_cpu_s() -> float:
    return time.process_time()


def dask_cpu(cal, iterations: int, workers: int = 2, particles: int = 20, seed: int = 1) -> dict:
    """CPU milliseconds per particle on a LocalCluster of ``workers`` over ``iterations`` swarms of
    random parameter sets (after one untimed swarm): the tasks' own threads, the worker processes
    (task, Dask and background threads), the client process (submission, the in-process scheduler)."""
    import numpy as np

    from ballscrew_cosim.calibration.dask_cluster import dask_client
    from ballscrew_cosim.calibration.thermal.calibrate import build_problem
    from ballscrew_cosim.calibration.thermal.executors import DaskEvaluator

    problem = build_problem(cal)
    rng = np.random.default_rng(seed)
    with dask_client(None, workers) as client:
        evaluator = DaskEvaluator(client, problem.cases, problem.targets)
        evaluator(problem.parameters(rng.random((particles, len(problem.names)))))
        w0, c0 = client.run(_process_cpu_s), time.process_time()
        task_s = 0.0
        for _ in range(iterations):
            params = problem.parameters(rng.random((particles, len(problem.names))))
            futures = [client.submit(_task_cpu, evaluator._cases, p, evaluator._targets, pure=False) for p in params]
            task_s += sum(cpu for _, cpu in client.gather(futures))
        c1, w1 = time.process_time(), client.run(_process_cpu_s)
    n = iterations * particles
    return {"task_thread": round(1000 * task_s / n, 1), "workers": round(1000 * sum(w1[k] - w0[k] for k in w0) / n, 1),
            "client": round(1000 * (c1 - c0) / n, 1)}


def _timed_task(cases, params, targets):
    """A calibration task that also records, on its worker, when it ran and the CPU its thread used."""
    from distributed import get_worker

    from ballscrew_cosim.calibration.thermal.models import evaluate_particle

    t0, c0 = time.time(), time.thread_time()
    result = evaluate_particle(cases, params, targets)
    worker = get_worker()
    spans = getattr(worker, "benchmark_spans", [])
    spans.append((t0, time.time(), time.thread_time() - c0))
    worker.benchmark_spans = spans
    return result


def _worker_spans(dask_worker=None):
    return getattr(dask_worker, "benchmark_spans", [])


def _worker_summary(spans: list, stamps: dict, iterations: int, t0: float) -> dict:
    """One worker's tasks (start, end, thread CPU) against the iteration stamps: its first task
    against the median later one, and its idle time per later iteration, from the previous
    iteration's end (the client's PSO update, checkpoint and submission) to its first task and
    from its last task to the iteration's end (the other worker's last task, gathering) [s]."""
    import statistics

    spans = sorted(spans)
    starts, ends = [], []
    for i in range(2, iterations + 1):
        lo, hi = stamps[f"iteration_{i - 1}"], stamps[f"iteration_{i}"]
        inside = [(a, b) for a, b, _ in spans if lo <= a < hi]
        starts.append(min(a for a, _ in inside) - lo)
        ends.append(hi - max(b for _, b in inside))
    return {"idle_before_first_task_s": round(statistics.median(starts), 3),
            "idle_after_last_task_s": round(statistics.median(ends), 3),
            "first_task_start": round(spans[0][0] - t0, 3), "first_task_wall_s": round(spans[0][1] - spans[0][0], 3),
            "later_task_wall_s": round(statistics.median(b - a for a, b, _ in spans[1:]), 3),
            "first_task_cpu_s": round(spans[0][2], 3),
            "later_task_cpu_s": round(statistics.median(c for _, _, c in spans[1:]), 3), "tasks": len(spans)}


def fixed_costs(cal_path: Path, iterations: int, out: Path) -> dict:
    """Time stamps [s from the start of ``calibrate``] of a 2-worker twin calibration of ``iterations``
    iterations, and each worker's first task against its later ones (see the module docstring)."""
    import contextlib
    import statistics

    import ballscrew_cosim.calibration.thermal.calibrate as calibrate_module
    from ballscrew_cosim.calibration.thermal import executors
    from ballscrew_cosim.calibration.thermal.config import load_calibration
    from ballscrew_cosim.calibration.thermal.twin import TwinDisturbance, make_twin_logs, truth_values, with_logs

    cal = load_calibration(cal_path, check_logs=False)
    logs = make_twin_logs(cal, truth_values(cal), out / "logs", disturbance=TwinDisturbance(seed=1))
    twin = with_logs(cal, logs, pso={**cal.pso.model_dump(), "iterations": iterations})
    stamps: dict[str, float] = {}
    seen: dict = {}

    def mark(name, function):
        def wrapper(*args, **kwargs):
            value = function(*args, **kwargs)
            stamps.setdefault(name, time.time())
            return value
        return wrapper

    original_client = calibrate_module.dask_client

    @contextlib.contextmanager
    def client_stamped(*args, **kwargs):
        stamps.setdefault("cluster_start_called", time.time())
        with original_client(*args, **kwargs) as client:
            stamps.setdefault("cluster_up", time.time())
            yield client
            seen["spans"] = client.run(_worker_spans)

    def on_iteration(state):
        stamps[f"iteration_{state.iteration}"] = time.time()

    calibrate_module.build_problem = mark("problem_built", calibrate_module.build_problem)
    calibrate_module.dask_client = client_stamped
    calibrate_module.DaskEvaluator = mark("scattered", calibrate_module.DaskEvaluator)
    calibrate_module.write_outputs = mark("outputs_written", calibrate_module.write_outputs)
    executors.evaluate_particle = _timed_task
    t0 = time.time()
    result = calibrate_module.calibrate(twin, out_dir=out, resume=False, executor="dask", workers=2,
                                        on_iteration=on_iteration, log=lambda s: None)
    stamps["returned"] = time.time()
    table = {k: round(v - t0, 3) for k, v in sorted(stamps.items(), key=lambda kv: kv[1])}
    later = [table[f"iteration_{i}"] - table[f"iteration_{i - 1}"] for i in range(3, iterations + 1)]
    workers = {address: _worker_summary(spans, stamps, iterations, t0) for address, spans in seen["spans"].items()}
    return {"stamps_s": table, "later_iteration_s": round(statistics.median(later), 3),
            # what ``wall_s`` (cluster closed, before the outputs) holds beyond ``iterations`` steady iterations
            "fixed_s": round(result["wall_s"] - statistics.median(later) * iterations, 3),
            "wall_s": round(result["wall_s"], 3), "workers": workers}


def load_average() -> float:
    return round(os.getloadavg()[0], 2)


def main() -> None:
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):   # as on a worker (before numpy)
        os.environ.setdefault(name, "1")
    from ballscrew_cosim.calibration.thermal.config import load_calibration
    from ballscrew_cosim.calibration.thermal.twin import run_twin

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--file", default=str(ROOT / "scenarios" / "calibration_nuts.yaml"))
    parser.add_argument("--iterations", type=int, default=100)
    parser.add_argument("--speedup-iterations", type=int, default=4)
    parser.add_argument("--out", default=str(ROOT / "results" / "benchmark_calibration"))
    parser.add_argument("--no-speedup", action="store_true")
    parser.add_argument("--speedup-only", action="store_true", help="only the 1- and 2-worker timing")
    parser.add_argument("--profile", type=int, metavar="PARTICLES", default=0,
                        help="only the CPU time per particle of a task's parts, over this many parameter sets")
    parser.add_argument("--dask-cpu", type=int, metavar="ITERATIONS", default=0,
                        help="only the CPU time per particle of tasks, workers and client on 2 workers")
    parser.add_argument("--fixed-costs", type=int, metavar="ITERATIONS", default=0,
                        help="only the time stamps of a twin calibration of this many iterations on 2 workers")
    args = parser.parse_args()
    out = Path(args.out)
    if args.fixed_costs:
        load_before = load_average()
        print(json.dumps({**fixed_costs(Path(args.file), args.fixed_costs, out / "fixed_costs"),
                          "load_average": [load_before, load_average()]}))
        return
    cal = load_calibration(args.file)
    load_before = load_average()
    if args.profile:
        ms = profile_evaluations(cal, args.profile)
        print(json.dumps({"particles": args.profile, "ms_cpu_per_particle": ms,
                          "load_average": [load_before, load_average()]}))
        return
    if args.dask_cpu:
        ms = dask_cpu(cal, args.dask_cpu)
        print(json.dumps({"iterations": args.dask_cpu, "particles": 20, "workers": 2, "ms_cpu_per_particle": ms,
                          "load_average": [load_before, load_average()]}))
        return
    if args.speedup_only:
        timing = speedup_run(cal, args.speedup_iterations, out)
        print(json.dumps({**timing, "load_average": [load_before, load_average()]}))
        return
    report = run_twin(Path(args.file), out / "twin", iterations=args.iterations, executor="dask", workers=2)
    timing = {"speedup_2_workers": None, "s_per_evaluation": None, "serial_share": None}
    if not args.no_speedup:
        timing = speedup_run(cal, args.speedup_iterations, out)
        print(f"speedup run ({timing['timed_iterations']} timed iterations): 1 worker {timing['t1_s']:.1f} s, "
              f"2 workers {timing['t2_s']:.1f} s, ratio {timing['speedup_2_workers']:.2f}")
    print(json.dumps({k: report[k] for k in ("truth", "start", "recovered", "relative_error", "tolerance_rel",
                                             "within_tolerance", "best_cost", "start_cost")}, indent=1))
    ident = report["identifiability"]
    print("singular values of J/sigma:", [f"{s:.3g}" for s in ident["singular_values"]])
    c = report["calibration"]
    print(json.dumps({"parameters": len(report["truth"]), "particles": c["particles"], "iterations": c["iterations"],
                      "evaluations": c["evaluations"], "wall_s": round(c["wall_s"], 1), "workers": c["workers"],
                      "speedup_2_workers": timing["speedup_2_workers"], "s_per_evaluation": timing["s_per_evaluation"],
                      "serial_share": timing["serial_share"], "load_average": [load_before, load_average()]}))


if __name__ == "__main__":
    main()
