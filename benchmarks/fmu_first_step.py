"""Time to the first completed thermal step of ``BallScrewThermal.fmu`` in a new process.

What an FMI tool's user waits for: a fresh Python process loads FMPy, unpacks the FMU into a new
temporary folder (as every tool does), instantiates, initialises (the FE model is built) and
completes one 1 s ``fmi2DoStep``. Measured from the moment the process is started:

- ``cold_cache_s``: with an empty per-user cache (``BALLSCREW_CACHE_DIR`` pointing at a new
  folder): numba compiles the thermal kernels;
- ``first_step_s``: the best of ``--repeats`` further fresh processes with that cache now warm
  (target: < 2 s).

Usage::

    python benchmarks/fmu_first_step.py [--repeats 5]

Prints, last, one JSON line ``{"first_step_s", "cold_cache_s", "repeats"}``.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
folder = extract(sys.argv[1])
md = read_model_description(folder)
slave = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="first_step")
refs = {v.name: v.valueReference for v in md.modelVariables}
slave.instantiate()
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
slave.setReal([refs["spindle_speed"], refs["nut_friction_torque"]], [52.36, 0.45])
slave.doStep(0.0, 1.0)
print("T1", slave.getReal([refs["T1"]])[0], flush=True)
"""


def time_first_step(fmu: Path, cache: Path) -> float:
    """Wall time [s] from starting a fresh process to its first completed thermal step."""
    env = dict(os.environ, BALLSCREW_CACHE_DIR=str(cache))
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(fmu)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    for line in proc.stdout:  # the step is done when the child prints; its exit is not waited for
        if line.startswith("T1"):
            elapsed = time.perf_counter() - start
            break
    else:
        raise RuntimeError(f"the child failed: {proc.stderr.read()[-2000:]}")
    proc.communicate()
    return elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    from ballscrew_cosim.fmi.build import build_fmus

    fmu = build_fmus(ROOT / "fmus")["BallScrewThermal"]
    with tempfile.TemporaryDirectory(prefix="ballscrew_cache_") as cache:
        cold = time_first_step(fmu, Path(cache))
        warm = [time_first_step(fmu, Path(cache)) for _ in range(args.repeats)]
    print(f"cold cache {cold:.2f} s; warm cache {', '.join(f'{w:.2f}' for w in warm)} s")
    print(json.dumps({"first_step_s": round(min(warm), 3), "cold_cache_s": round(cold, 3),
                      "repeats": args.repeats}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
