"""Benchmark: one load case of the mechanical model (Static Implicit, default load steps), default rig.

Prints the timing of the first solve (preprocessor: condensation, preload equilibrium) and, as its
LAST line, one JSON line {"balls", "dofs", "ms_per_load_case", "newton_iterations"}: the median wall
time of a warm-started load case (the displacement-test loads 1000..6000 N in turn, each from the
Static Equilibrium state, as in the co-simulation where the model is reused) and the Newton
iterations of the 6000 N case. Target: under 15 ms with ring compliance and radial expansion on.
"""
from __future__ import annotations

import os

# one thread: the dense 256 x 256 Cholesky gains nothing from threads, and the machine is shared
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json  # noqa: E402
import statistics
import time

from ballscrew_mechanical import MechanicalModel, MechanicalOptions  # noqa: E402
from ballscrew_rig import default_rig_path, load_rig  # noqa: E402


def main(repeats: int = 5) -> dict:
    rig = load_rig(default_rig_path())
    t0 = time.perf_counter()
    model = MechanicalModel(rig, MechanicalOptions(load_job="static_implicit"))
    res = model.solve(None, 0.0)
    t_first = time.perf_counter() - t0
    print(f"build + preprocessor + Static Equilibrium: {t_first * 1e3:.1f} ms")
    times, cpu, iterations = [], [], 0
    for _ in range(repeats):
        for load in (1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0):
            t, c = time.perf_counter(), time.process_time()
            res = model.solve(None, load)
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
            iterations = res.iterations
    out = {"balls": int(res.balls.n), "dofs": int(model.n_dofs),
           "ms_per_load_case": round(statistics.median(times) * 1e3, 2), "newton_iterations": int(iterations)}
    print(f"load steps {model.options.load_steps}, retained (condensed) DOFs "
          f"{len(next(iter(model._configs.values())).R)}, wall min {min(times) * 1e3:.1f} ms, "
          f"max {max(times) * 1e3:.1f} ms, CPU median {statistics.median(cpu) * 1e3:.1f} ms")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
