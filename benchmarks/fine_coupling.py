"""Strong coupling at the thermal time step: ``wzl_500rpm_scaled_uh`` (measured Stribeck curve scaled
by Steinert, so the friction feeds back) for 3 h with an exchange every 1 s (10,800 exchanges), in
process and through the FMI 3.0 and FMI 2.0 FMUs.

Each way runs in a fresh Python process with single-threaded BLAS, after a 20 s warm-up run in
that process (imports, compiled thermal kernels, FMU unpacking); the time covers building the sides
and the whole run (cold mechanics, the exchanges, warm mechanics). In process, every mechanical
solve is timed in CPU time (``time.process_time``: less disturbed than wall time on a shared
machine) and so is every friction-curve evaluation inside it; the model's solver counters give
the Newton iterations and residual evaluations.

Prints, last, one JSON line ``{wall_inprocess_s, wall_fmu3_s, wall_fmu2_s, solves, ms_per_solve,
newton_iterations_per_solve, friction_curve_ms, ...}``: ``ms_per_solve`` the median CPU time of an
exchange's mechanical solve (friction curve included), ``friction_curve_ms`` the median of the
curve evaluation, both in process; plus the warm results of each way (``warm``: displacement of
every warm load case [um], warm preload [N]) and ``ratio_fmu3`` / ``ratio_fmu2`` (FMU wall / in
process wall). The benchmark fails (exit 1) when the ways disagree in their solves or by more
than 1e-9 relative in the warm results.

Usage::

    python benchmarks/fine_coupling.py [--duration-s 10800] [--ways inprocess,fmu3,fmu2]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "wzl_500rpm_scaled_uh.yaml"
WAYS = ("inprocess", "fmu3", "fmu2")
FMI_VERSION = {"fmu2": 2, "fmu3": 3}
EXCHANGE_S = 1.0
AGREEMENT = 1e-9
"""Relative agreement of the warm results between the ways (FMU == in-process, docs/interfaces.md)."""


def fine_scenario(duration_s: float):
    """The scenario with ``duration_s`` and one exchange per second."""
    from ballscrew_cosim.scenario import load_scenario

    base = load_scenario(SCENARIO)
    data = base.model_dump()
    data["duration_s"] = duration_s
    data["coupling"] = {"method": "uh", "exchange_steps": round(duration_s / EXCHANGE_S)}
    scenario = type(base).model_validate(data)
    scenario._base_dir = base._base_dir
    return scenario


class _Timed:
    """CPU time of every call of ``owner.name`` (a method), kept in ``times``; with ``counters``
    (a callable giving a dict of counters) also the counters' increase over each call."""

    def __init__(self, owner, name: str, counters=None) -> None:
        self.times: list[float] = []
        self.work: list[dict] = []
        original = getattr(owner, name)

        def timed(*args, **kwargs):
            before = counters() if counters else None
            start = time.process_time()
            try:
                return original(*args, **kwargs)
            finally:
                self.times.append(time.process_time() - start)
                if before is not None:
                    after = counters()
                    self.work.append({k: after[k] - before[k] for k in after})

        setattr(owner, name, timed)


def _sides(scenario, way: str):
    from ballscrew_cosim.coupling.sides import make_sides

    if way in FMI_VERSION:
        return make_sides(scenario.with_fmi_version(FMI_VERSION[way]), "fmu")[:2]
    return make_sides(scenario, way)[:2]


def _summary(result) -> dict:
    return {"warm_displacement_um": [lc.warm.displacement_m * 1e6 for lc in result.load_cases],
            "warm_preload_N": result.friction_warm.preload_force_N,
            "cold_preload_N": result.friction_cold.preload_force_N,
            "solves": result.mechanical_solves, "exchanges": result.exchange_steps}


def one(way: str, duration_s: float) -> dict:
    """Run one way in this process; its wall time, the run's summary and (in process) the work."""
    from ballscrew_cosim.coupling.master import run_coupling

    warm = fine_scenario(20.0)
    thermal, mechanical = _sides(warm, way)
    try:
        run_coupling(warm, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()
    scenario = fine_scenario(duration_s)
    scenario._rig = warm.rig_data
    start = time.perf_counter()
    cpu = time.process_time()
    thermal, mechanical = _sides(scenario, way)
    solves = curves = None
    if way == "inprocess":
        from ballscrew_mechanical import model as mechanical_model

        model = mechanical._model
        counters = (lambda: dict(vars(model.solver_counts))) if hasattr(model, "solver_counts") else None
        solves = _Timed(mechanical, "solve", counters)
        curves = _Timed(mechanical_model.MechanicalModel, "_friction_curve")
    try:
        result = run_coupling(scenario, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()
    out = {"wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu, **_summary(result)}
    if solves is not None:
        # the exchanges' solves: after the cold friction state and load cases, before the warm ones
        first = len(result.load_cases) + 1
        exchange = slice(first, first + result.exchange_steps)
        work = solves.work[exchange]
        out.update(ms_per_solve=statistics.median(solves.times[exchange]) * 1e3,
                   ms_per_solve_mean=statistics.fmean(solves.times[exchange]) * 1e3,
                   friction_curve_ms=statistics.median(curves.times) * 1e3,
                   exchange_work={k: statistics.fmean(w[k] for w in work) for k in work[0]} if work else None)
    return out


def _agree(a: float, b: float) -> bool:
    return abs(a - b) <= AGREEMENT * max(abs(a), abs(b), 1e-12)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=10800.0, help="simulated time [s] (default 3 h)")
    parser.add_argument("--ways", default=",".join(WAYS), help="comma-separated subset of " + ", ".join(WAYS))
    parser.add_argument("--one", choices=WAYS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one(args.one, args.duration_s)))
        return 0
    ways = [w for w in args.ways.split(",") if w]
    bad = [w for w in ways if w not in WAYS]
    if bad:
        print(f"--ways: value {bad[0]!r}; allowed: {', '.join(WAYS)}", file=sys.stderr)
        return 2
    if any(w in FMI_VERSION for w in ways):   # build once, outside the timings
        from ballscrew_cosim.coupling.fmu_parameters import scenario_rig_file
        from ballscrew_cosim.fmi.backend import fmu_dir_for
        from ballscrew_cosim.fmi.build import build_fmus

        rig_file = scenario_rig_file(fine_scenario(args.duration_s))
        for w in ways:
            if w in FMI_VERSION:
                build_fmus(fmu_dir_for(rig_file), rig_path=rig_file, fmi_version=FMI_VERSION[w])
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    runs = {}
    for way in ways:
        proc = subprocess.run([sys.executable, __file__, "--one", way, "--duration-s", str(args.duration_s)],
                              capture_output=True, text=True, env=env, check=False)
        if proc.returncode != 0:
            print(proc.stderr[-3000:], file=sys.stderr)
            return 1
        runs[way] = json.loads(proc.stdout.strip().splitlines()[-1])
        print(f"{way}: {runs[way]['wall_s']:.1f} s wall, {runs[way]['cpu_s']:.1f} s CPU, "
              f"{runs[way]['solves']} solves", file=sys.stderr)
    first = runs[ways[0]]
    failures = []
    for way, r in runs.items():
        if r["solves"] != first["solves"] or r["exchanges"] != first["exchanges"]:
            failures.append(f"{way}: {r['solves']} solves / {r['exchanges']} exchanges, {ways[0]}: "
                            f"{first['solves']} / {first['exchanges']}")
        values = [r["warm_preload_N"], *r["warm_displacement_um"]]
        ref = [first["warm_preload_N"], *first["warm_displacement_um"]]
        if not all(_agree(a, b) for a, b in zip(values, ref)):
            failures.append(f"{way}: warm results {values} differ from {ways[0]}'s {ref} by more than {AGREEMENT:g}")
    out = {f"wall_{'fmu2' if w == 'fmu2' else w}_s": round(r["wall_s"], 2) for w, r in runs.items()}
    out = {"wall_inprocess_s": out.get("wall_inprocess_s"), "wall_fmu3_s": out.get("wall_fmu3_s"),
           "wall_fmu2_s": out.get("wall_fmu2_s"), "solves": first["solves"]}
    ip = runs.get("inprocess")
    if ip is not None:
        work = ip.get("exchange_work") or {}
        out.update(ms_per_solve=round(ip["ms_per_solve"], 2), ms_per_solve_mean=round(ip["ms_per_solve_mean"], 2),
                   newton_iterations_per_solve=round(work["iterations"], 3) if work else None,
                   residuals_per_solve=round(work["residuals"], 3) if work else None,
                   factorisations_per_solve=round(work["factorisations"], 3) if work else None,
                   friction_curve_ms=round(ip["friction_curve_ms"], 2), cpu_inprocess_s=round(ip["cpu_s"], 2))
        for w in FMI_VERSION:
            if w in runs:
                out[f"ratio_{w}"] = round(runs[w]["wall_s"] / ip["wall_s"], 3)
    out.update(duration_s=args.duration_s, exchanges=first["exchanges"],
               warm={w: {"displacement_um": [round(d, 6) for d in r["warm_displacement_um"]],
                         "preload_N": round(r["warm_preload_N"], 4)} for w, r in runs.items()})
    for line in failures:
        print("FAIL: " + line, file=sys.stderr)
    print(json.dumps(out))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
