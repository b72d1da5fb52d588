"""Cost of the FMU layer: UH of the reference scenario with 180 exchange steps, three ways.

1. ``uh_fmu_s``: our master on the two FMUs through FMPy;
2. ``uh_inprocess_s``: our master on the model objects;
3. ``libcosim_s``: OSP libcosim (fixed-step, plain connections) on the same FMUs.

All three do the same mechanical work: the load cases are reduced to the preload state, which is
the state solved at every exchange (our master adds only the three warm travel positions of
Fig. 52). Each runs in a fresh Python process (no cache shared between them), with single-threaded BLAS
(one scenario on one core, DESIGN.md; also steadier timings on a shared machine), after a short
warm-up run in that process (imports, compiled kernels); the time covers building the models
(instantiation) and the whole run. Prints, last, one JSON line
``{"uh_fmu_s", "uh_inprocess_s", "ratio", "libcosim_s"}`` with ratio = fmu / in-process
(targets: ratio <= 1.2; our master no slower than libcosim).

Usage::

    /work/venv/bin/python benchmarks/cosim_overhead.py [--scenario scenarios/wzl_500rpm_nuh.yaml] [--steps 180]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def uh_scenario(path: Path, steps: int, duration_s: float | None = None):
    from ballscrew_cosim.scenario import load_scenario

    base = load_scenario(path)
    data = base.model_dump()
    data["coupling"] = {"method": "uh", "exchange_steps": steps}
    data["load_cases"] = {"axial_loads_N": [0.0]}  # the preload state only: the work libcosim does too
    if duration_s is not None:
        data["duration_s"] = duration_s
    scenario = type(base).model_validate(data)
    scenario._base_dir = base._base_dir
    return scenario


def _run(way: str, scenario, fmus) -> None:
    if way == "libcosim":
        from ballscrew_cosim.fmi.libcosim_uh import run_uh_libcosim

        run_uh_libcosim(scenario, fmus)
        return
    from ballscrew_cosim.coupling.master import run_coupling
    from ballscrew_cosim.coupling.sides import make_sides

    thermal, mechanical, _ = make_sides(scenario, way)
    try:
        run_coupling(scenario, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()


def one(way: str, path: Path, steps: int, duration_s: float | None = None) -> float:
    """Wall time of one way [s] (run in this process).

    A 120 s warm-up run first imports everything and compiles the thermal model's numba kernels
    (libcosim unpacks the FMUs into a fresh folder each run, so their on-disk kernel cache never
    hits); then the FMUs' pools of built models are emptied, so the timed run builds its models
    like the in-process one does, all three from the same (already parsed) rig.
    """
    from ballscrew_cosim.fmi.build import build_fmus

    fmus = build_fmus(ROOT / "fmus")
    warm = uh_scenario(path, 2, duration_s=120.0)
    _run(way, warm, fmus)
    pools = {".ballscrew_thermal.fmi2_slave": "_MODEL_POOL", ".ballscrew_mechanical.fmi2_slave": "_PRISTINE_MODELS"}
    for name, module in list(sys.modules.items()):  # the FMUs' vendored slave modules (unique per build)
        for suffix, pool in pools.items():
            if name.endswith(suffix) and "_src." in name:
                getattr(module, pool).clear()
    scenario = uh_scenario(path, steps, duration_s)
    scenario._rig = warm.rig_data  # the same rig object, as the FMUs reuse theirs (per-rig caches alike)
    start = time.perf_counter()
    _run(way, scenario, fmus)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "wzl_500rpm_nuh.yaml"))
    parser.add_argument("--steps", type=int, default=180)
    parser.add_argument("--one", choices=["fmu", "inprocess", "libcosim"], help=argparse.SUPPRESS)
    parser.add_argument("--duration", type=float, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps({"seconds": one(args.one, Path(args.scenario), args.steps, args.duration)}))
        return 0
    from ballscrew_cosim.fmi.build import build_fmus

    build_fmus(ROOT / "fmus")  # once, outside the timings
    times = {}
    import os

    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    for way in ("inprocess", "fmu", "libcosim"):
        proc = subprocess.run([sys.executable, __file__, "--one", way, "--scenario", args.scenario,
                               "--steps", str(args.steps)], capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            print(proc.stderr[-3000:], file=sys.stderr)
            return 1
        times[way] = json.loads(proc.stdout.strip().splitlines()[-1])["seconds"]
        print(f"{way}: {times[way]:.2f} s", file=sys.stderr)
    print(json.dumps({"uh_fmu_s": round(times["fmu"], 3), "uh_inprocess_s": round(times["inprocess"], 3),
                      "ratio": round(times["fmu"] / times["inprocess"], 3),
                      "libcosim_s": round(times["libcosim"], 3)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
