"""Cost of the FMU layer: UH of the reference scenario with 180 exchange steps, four ways.

1. ``uh_fmu_s``: our master on the two FMI 2.0 FMUs through FMPy (element scalars: 723 coupling
   temperatures, 56 curve torques and 6 x 168 ball values per exchange, each a value reference);
2. ``uh_fmu3_s``: our master on the two FMI 3.0 FMUs through FMPy (issue 14: each array one value
   reference, every array of a side in one fmi3GetFloat64 / fmi3SetFloat64 call);
3. ``uh_inprocess_s``: our master on the model objects;
4. ``libcosim_s``: OSP libcosim (fixed-step, plain connections) on the FMI 2.0 FMUs (libcosim has no FMI 3.0).

All four do the same mechanical work: the load cases are reduced to the preload state, which is
the state solved at every exchange (our master adds only the three warm travel positions of
Fig. 52). Each runs in a fresh Python process (no cache shared between them), with single-threaded BLAS
(one scenario on one core, DESIGN.md; also steadier timings on a shared machine), after a short
warm-up run in that process (imports, compiled kernels); the time covers building the models
(instantiation) and the whole run; with ``--repeats n`` each way runs n times (fresh processes,
alternating) and the best is kept. Prints, last, one JSON line
``{"uh_fmu_s", "uh_fmu3_s", "uh_inprocess_s", "ratio", "ratio_fmu3_fmu2", "libcosim_s"}`` with
ratio = fmu / in-process and ratio_fmu3_fmu2 = fmu3 / fmu (targets: ratio <= 1.2; FMI 3.0 no slower
than FMI 2.0, ratio_fmu3_fmu2 <= 1; our master no slower than libcosim), and
``exchange_io_fmu_us`` / ``exchange_io_fmu3_us``: the data one exchange moves through the FMI calls
alone (coupling temperatures thermal -> master -> mechanical, friction curve and per-ball results
mechanical -> master -> thermal; no step, no solve), mean of 300 [us].

Usage::

    python benchmarks/cosim_overhead.py [--scenario scenarios/wzl_500rpm_nuh.yaml] [--steps 180]
                                        [--repeats 1] [--fmus fmus]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WAYS = ("inprocess", "fmu", "fmu3", "libcosim")
FMI_VERSION = {"fmu": 2, "fmu3": 3}
"""The FMU ways and their FMI version (``fmu.fmi_version``)."""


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

    if way in FMI_VERSION:
        thermal, mechanical, _ = make_sides(scenario.with_fmi_version(FMI_VERSION[way]), "fmu")
    else:
        thermal, mechanical, _ = make_sides(scenario, way)
    try:
        run_coupling(scenario, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()


def exchange_io_s(way: str, path: Path, repeats: int = 300) -> float:
    """Mean time [s] of the FMI calls that move one exchange's data (FMU ways; no step, no solve).

    The mechanical outputs are read from one solved state (reading them again solves nothing); its
    inputs are set in a second loop, after the reads (a set marks the model for a solve)."""
    from ballscrew_rig.friction_curve import FrictionCurve

    from ballscrew_cosim.coupling.sides import make_sides
    from ballscrew_cosim.fmi.backend import ball_variables, curve_variable

    scenario = uh_scenario(path, 2, duration_s=120.0).with_fmi_version(FMI_VERSION[way])
    thermal, mechanical, _ = make_sides(scenario, "fmu")
    try:
        curve = FrictionCurve.measured(scenario.rig_data)
        get_results = mechanical.instance.real_getter(
            [curve_variable("torque", len(curve.torques_Nm))] + ball_variables(scenario.rig_data.balls_total))
        mechanical.solve()
        start = time.perf_counter()
        for _ in range(repeats):
            temperatures = thermal.coupling_temperatures()
            get_results()
            thermal.set_inputs(curve, scenario.ambient_K)
        reads = time.perf_counter() - start
        start = time.perf_counter()
        for _ in range(repeats):
            mechanical.set_inputs(temperatures, 0.0, 0.0, scenario.load_case_nut_positions_m[1], scenario.ambient_K)
        return (reads + time.perf_counter() - start) / repeats
    finally:
        thermal.close()
        mechanical.close()


def one(way: str, path: Path, steps: int, fmu_dir: Path, duration_s: float | None = None) -> float:
    """Wall time of one way [s] (run in this process).

    A 120 s warm-up run first imports everything and compiles the thermal model's numba kernels
    (libcosim unpacks the FMUs into a fresh folder each run, so their on-disk kernel cache never
    hits); then the FMUs' pools of built models are emptied, so the timed run builds its models
    like the in-process one does, all three from the same (already parsed) rig.
    """
    from ballscrew_cosim.fmi.build import build_fmus

    fmus = build_fmus(fmu_dir)
    warm = uh_scenario(path, 2, duration_s=120.0)
    _run(way, warm, fmus)
    pools = {".ballscrew_thermal.fmu_adapter": "_MODEL_POOL", ".ballscrew_mechanical.fmu_adapter": "_PRISTINE_MODELS"}
    for name, module in list(sys.modules.items()):  # the FMUs' vendored adapter modules (unique per build)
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
    parser.add_argument("--repeats", type=int, default=1, help="runs of each way; the best is kept (default 1)")
    parser.add_argument("--fmus", default=str(ROOT / "fmus"), help="FMU folder of the libcosim way (default: fmus)")
    parser.add_argument("--one", choices=WAYS, help=argparse.SUPPRESS)
    parser.add_argument("--duration", type=float, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        out = {"seconds": one(args.one, Path(args.scenario), args.steps, Path(args.fmus), args.duration)}
        if args.one in FMI_VERSION:
            out["exchange_io_s"] = exchange_io_s(args.one, Path(args.scenario))
        print(json.dumps(out))
        return 0
    from ballscrew_cosim.fmi.backend import fmu_dir_for, scenario_rig_file
    from ballscrew_cosim.fmi.build import build_fmus

    build_fmus(Path(args.fmus))  # once, outside the timings (and those of the master's FMU ways:)
    rig_file = scenario_rig_file(uh_scenario(Path(args.scenario), args.steps))
    for version in FMI_VERSION.values():
        build_fmus(fmu_dir_for(rig_file), rig_path=rig_file, fmi_version=version)
    times: dict[str, list[float]] = {way: [] for way in WAYS}
    io: dict[str, list[float]] = {way: [] for way in FMI_VERSION}
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    for _ in range(args.repeats):
        for way in WAYS:
            proc = subprocess.run([sys.executable, __file__, "--one", way, "--scenario", args.scenario,
                                   "--steps", str(args.steps), "--fmus", args.fmus], capture_output=True, text=True,
                                  env=env, check=False)
            if proc.returncode != 0:
                print(proc.stderr[-3000:], file=sys.stderr)
                return 1
            result = json.loads(proc.stdout.strip().splitlines()[-1])
            times[way].append(result["seconds"])
            if way in io:
                io[way].append(result["exchange_io_s"])
            print(f"{way}: {times[way][-1]:.2f} s", file=sys.stderr)
    best = {way: min(t) for way, t in times.items()}
    print(json.dumps({"uh_fmu_s": round(best["fmu"], 3), "uh_fmu3_s": round(best["fmu3"], 3),
                      "uh_inprocess_s": round(best["inprocess"], 3),
                      "ratio": round(best["fmu"] / best["inprocess"], 3),
                      "ratio_fmu3_fmu2": round(best["fmu3"] / best["fmu"], 3),
                      "libcosim_s": round(best["libcosim"], 3),
                      "exchange_io_fmu_us": round(min(io["fmu"]) * 1e6), "exchange_io_fmu3_us": round(min(io["fmu3"]) * 1e6)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
