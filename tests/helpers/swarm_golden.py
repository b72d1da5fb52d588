"""A reduced thesis nut calibration on the real thermal model, and the record of its swarm.

``scenarios/calibration_nuts.yaml`` (6 parameters, the twin logs, both speeds at their own
increments and the 60 s comparison) with 30 min per speed, 6 particles and 3 iterations: every
task runs the same model build, cycle heat integral and stepper as the thesis-size benchmark, in a
few seconds. :func:`record` is what ``tests/calibration/data/swarm_nuts_small.json`` holds: every
particle's per-sensor MSPE (Eq. 50) of every iteration, the cost history and the final swarm.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from helpers import ROOT

NUTS = ROOT / "scenarios" / "calibration_nuts.yaml"
GOLDEN = Path(__file__).resolve().parents[1] / "calibration" / "data" / "swarm_nuts_small.json"
DURATION_S = 1800.0
PARTICLES = 6
ITERATIONS = 3


def small_nuts_calibration():
    """The reduced calibration (a ``CalibrationFile``)."""
    from ballscrew_cosim.calibration.thermal.config import load_calibration

    cal = load_calibration(NUTS)
    data = cal.model_dump()
    for e in data["experiments"]:
        e["duration_s"] = DURATION_S
        e["log"] = str(cal.log_path(cal.experiments[[x.name for x in cal.experiments].index(e["name"])]))
    data["pso"].update(swarm_size=PARTICLES, iterations=ITERATIONS)
    new = type(cal).model_validate(data)
    new._base_dir = cal.base_dir
    return new


def record(evaluator_factory) -> dict:
    """Run the reduced calibration's swarm with ``evaluator_factory(problem)`` (a callable of the
    parameter dicts -> per-sensor MSPE (particles, experiments, sensors)) and record it."""
    from ballscrew_cosim.calibration.thermal.calibrate import build_problem, run_swarm

    problem = build_problem(small_nuts_calibration())
    evaluate = evaluator_factory(problem)
    mspe = []

    def recording(params):
        values = np.asarray(evaluate(params), dtype=float)
        mspe.append(values.tolist())
        return values

    state, _ = run_swarm(problem, recording, ITERATIONS, log=lambda s: None)
    return {"mspe": mspe, "history": [float(f) for f in state.history], "x": state.x.tolist(),
            "gbest_x": state.gbest_x.tolist(), "gbest_f": float(state.gbest_f)}
