"""Thermal model benchmark: default rig, 500 rpm pendulum, 3 h at 1 s increments.

Prints a few lines of context and, as its LAST line, one JSON object:
{"nodes", "steps", "wall_s", "step_over_solve", "energy_balance_rel", "T1_final_degC", "T15_final_degC"}

wall_s is the time of ``ThermalModel.simulate`` for the 3 h, best of ``--repeats`` runs (default 3;
the machine is shared, the best run is the one least disturbed; model construction excluded, printed
separately; the compiled time loop is compiled, or loaded from numba's cache, by the first run and the
best run is a later one). step_over_solve = (wall_s / steps) / (one solve), where wall_s / steps is the
mean cost of a time step with everything ``simulate`` does (inputs, convection refreshes, records, the
compiled loop), and one solve is the mean time of one forward and back substitution with the same
factorised matrix by the time loop's own solve: ``kernel.repeat_banded_solve`` runs the envelope
substitution on the dpbtrf factor (``kernel.envelope_solve``) 20,000 times in one compiled call (best of one batch after each run and 3 at the end), so neither
number contains Python dispatch per solve. The time of one dpbtrs call from Python (scipy.linalg.lapack) is printed for context.
Targets: wall_s < 1, step_over_solve <= 1.5, energy_balance_rel <= 1e-6.

Usage: python benchmarks/thermal_3h.py [--rpm 500] [--duration-s 10800] [--refinement 1]
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from ballscrew_rig import PendulumCycle, default_rig_path, load_rig
from ballscrew_thermal import ThermalModel
from ballscrew_thermal.kernel import repeat_banded_solve


def stribeck_torque(rig):
    """Nut friction torque [N m] as a function of |omega| [rad/s], from the rig's measured table."""
    tab = rig.stribeck_table
    speeds, torques = np.array(tab.speed_rpm), np.array(tab.torque_Nm)
    return lambda w: np.interp(np.abs(w) * 60.0 / (2.0 * math.pi), speeds, torques)


def pendulum(rig, rpm: float) -> PendulumCycle:
    """The thermal test cycle: 0.5 m stroke, given speed, 100 rad/s^2, 1 s dwell, from the first position."""
    return PendulumCycle(0.5, rpm * 2.0 * math.pi / 60.0, 100.0, 1.0, rig.nut_center_range_m()[0],
                         rig.spindle.thread.lead_m)


def solve_time_s(model: ThermalModel, repeats: int = 20000, batches: int = 3) -> float:
    """Mean time of one solve by the time loop's own compiled banded solve on the model's factor.

    ``repeat_banded_solve`` does ``repeats`` solves (copy of the right-hand side, forward and back
    substitution) in one compiled call, so no Python dispatch is counted; best of ``batches``.
    """
    factor = model._factor(model.time_increment_s)
    rhs = np.random.default_rng(0).random(factor.n) + 300.0
    out = np.empty_like(rhs)
    repeat_banded_solve(factor.factor, rhs, out, 1)         # compiled (or loaded from the cache) here
    best = math.inf
    for _ in range(batches):
        t0 = time.perf_counter()
        repeat_banded_solve(factor.factor, rhs, out, repeats)
        best = min(best, (time.perf_counter() - t0) / repeats)
    return best


def lapack_solve_time_s(model: ThermalModel, repeats: int = 20000) -> float:
    """Mean time of one LAPACK dpbtrs call from Python on the same factor (context only)."""
    factor = model._factor(model.time_increment_s)
    rhs = np.random.default_rng(0).random(factor.n) + 300.0
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(repeats):
            factor._dpbtrs(factor.factor, rhs, lower=0)
        best = min(best, (time.perf_counter() - t0) / repeats)
    return best


def run(rpm: float = 500.0, duration_s: float = 10800.0, refinement: int = 1, record_every_s: float = 60.0,
        repeats: int = 1):
    """Build the model and run the pendulum; wall time = best of ``repeats`` runs from the cold state.
    After each run a batch of solves is timed (:func:`solve_time_s`), so that the best run and the best
    solve batch come from equally disturbed moments of a shared machine (the best solve: ``run.solve_s``)."""
    rig = load_rig(default_rig_path())
    if refinement != 1:
        rig = rig.model_copy(update={"thermal_mesh": rig.thermal_mesh.model_copy(update={"refinement": refinement})})
    t0 = time.perf_counter()
    model = ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=1.0)
    build_s = time.perf_counter() - t0
    cycle, torque = pendulum(rig, rpm), stribeck_torque(rig)
    wall = solve = math.inf
    for _ in range(repeats):
        model.reset()
        t0 = time.perf_counter()
        c0 = time.process_time()
        log = model.simulate(cycle, duration_s, torque, 293.15, record_every_s)
        wall = min(wall, time.perf_counter() - t0)
        run.cpu_s = time.process_time() - c0
        solve = min(solve, solve_time_s(model, batches=1))
    steps = int(round(duration_s / model.time_increment_s))
    run.solve_s = solve
    return model, log, wall, steps, build_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rpm", type=float, default=500.0)
    ap.add_argument("--duration-s", type=float, default=10800.0)
    ap.add_argument("--refinement", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3, help="wall time = best of this many runs")
    args = ap.parse_args()
    model, log, wall, steps, build_s = run(args.rpm, args.duration_s, args.refinement, repeats=args.repeats)
    solve = min(run.solve_s, solve_time_s(model))
    lapack_solve = lapack_solve_time_s(model)
    factor = model._factor(model.time_increment_s)
    last = log.iloc[-1]
    print(f"build {build_s:.2f} s (mesh, matrices, factorisation; CoolProp import included), "
          f"bandwidth {factor.bandwidth}, one solve {solve * 1e6:.1f} us (dpbtrs from Python "
          f"{lapack_solve * 1e6:.1f} us), one step {wall / steps * 1e6:.1f} us, "
          f"CPU time of the last run {run.cpu_s:.3f} s")
    print("final sensors [degC]: " + ", ".join(f"{k} {last[k] - 273.15:.2f}" for k in
                                                ("T1", "T6", "T9", "T13", "T15", "T17", "T18")))
    print(json.dumps({"nodes": int(model.network.n_nodes), "steps": steps, "wall_s": round(wall, 4),
                      "step_over_solve": round(wall / steps / solve, 3),
                      "energy_balance_rel": float(f"{last['energy_balance_rel']:.3e}"),
                      "T1_final_degC": round(float(last["T1"]) - 273.15, 4),
                      "T15_final_degC": round(float(last["T15"]) - 273.15, 4)}))


if __name__ == "__main__":
    main()
