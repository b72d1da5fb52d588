"""Cost of the FMU layer: UH of the reference scenario with 180 exchange steps, four ways.

1. ``uh_fmu_s``: our master on the two FMI 2.0 FMUs through FMPy (element scalars: 723 coupling
   temperatures, 56 curve torques and 6 x 168 ball values per exchange, each a value reference);
2. ``uh_fmu3_s``: our master on the two FMI 3.0 FMUs through FMPy (each array one value
   reference, every array of a side in one fmi3GetFloat64 / fmi3SetFloat64 call);
3. ``uh_inprocess_s``: our master on the model objects;
4. ``libcosim_s``: OSP libcosim (fixed-step, plain connections) on the FMI 2.0 FMUs (libcosim has no FMI 3.0).

All four do exactly the same work, that of libcosim's fixed-step UH: the mechanics solved twice cold
(at initialisation and in the first step, Jacobi) and once per exchange with the temperatures the
thermal side reached, N + 2 solves in all, N + 1
thermal intervals (libcosim steps the thermal FMU once more to get the mechanics of the final
temperatures, Jacobi), and the same values kept: the sensors after N intervals and displacement,
preload and torque of the final temperatures. Our master's ways run its
:class:`~ballscrew_cosim.coupling.session.Session` for that (cold solve, N exchanges, one more
thermal interval), without the load cases and travel positions of a full run. Every way counts
its mechanical solves (``MechanicalModel.solve`` calls, inside the FMUs too) and the FMI calls that
reach each FMU (the slave's FMI methods); the benchmark prints both per way and fails (exit 1)
when the solves differ or the kept values differ by more than 1e-9 relative (scenario without
friction feedback, where Jacobi and Gauss-Seidel give the same numbers). Each runs in a fresh Python process (no cache shared between them), with single-threaded BLAS
(one scenario on one core, as a user's run; also steadier timings on a shared machine), after a short
warm-up run in that process (imports, compiled kernels); the time covers building the models
(instantiation) and the whole run; with ``--repeats n`` each way runs n times (fresh processes,
alternating) and the best is kept. Prints, last, one JSON line
``{"uh_fmu_s", "uh_fmu3_s", "uh_inprocess_s", "ratio", "ratio_fmu3_fmu2", "libcosim_s"}`` with
ratio = fmu / in-process and ratio_fmu3_fmu2 = fmu3 / fmu of the best runs (targets: ratio <= 1.1 for both FMI versions; FMI 3.0 no slower
than FMI 2.0, ratio_fmu3_fmu2 <= 1; our master no slower than libcosim), ``ratio_fmu_median`` /
``ratio_fmu3_median``: the median over the rounds of each round's FMU run over its in-process run
(the ways of a round run one right after the other, so a drift of the machine's speed between rounds
cancels); with ``--interleave N`` also ``ratio_fmu_interleaved`` / ``ratio_fmu3_interleaved``: the median of
N rounds' ratios with the three ways alternating in one process (:func:`interleaved`; the tightest
pairing on a machine whose speed drifts), and
``exchange_io_fmu_us`` / ``exchange_io_fmu3_us``: the data one exchange moves through the FMI calls
alone (coupling temperatures thermal -> master -> mechanical, friction curve and per-ball results
mechanical -> master -> thermal; no step, no solve), mean of 300 [us].

Usage::

    python benchmarks/cosim_overhead.py [--scenario scenarios/wzl_500rpm_nuh.yaml] [--steps 180]
                                        [--repeats 1] [--interleave 0] [--fmus fmus]
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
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


def _run(way: str, scenario, fmus) -> dict:
    """One way's run; the values it keeps (sensors after N intervals, mechanics of the final temperatures)."""
    if way == "libcosim":
        from ballscrew_cosim.coupling.other_tools import run_uh_libcosim

        r = run_uh_libcosim(scenario, fmus)
        return {"sensors_K": r["sensors_K"], **{k: r[k] for k in MECHANICAL_KEPT}}
    from ballscrew_cosim.coupling.sides import make_sides

    if way in FMI_VERSION:
        thermal, mechanical, _ = make_sides(scenario.with_fmi_version(FMI_VERSION[way]), "fmu")
    else:
        thermal, mechanical, _ = make_sides(scenario, way)
    try:
        return _libcosim_work(scenario, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()


def _libcosim_work(scenario, thermal, mechanical) -> dict:
    """libcosim's fixed-step UH on our master's session: the cold solve, N exchanges, one more
    thermal interval (libcosim's final step); keeps what :func:`run_uh_libcosim` returns."""
    import numpy as np
    from ballscrew_cosim.coupling.plan import CouplingPlan
    from ballscrew_cosim.coupling.protocol import COUPLING_COMPONENTS
    from ballscrew_cosim.coupling.recorder import Recorder
    from ballscrew_cosim.coupling.session import Session
    from ballscrew_cosim.fmi.ssp import SENSORS

    plan = CouplingPlan.from_scenario(scenario)
    session = Session(plan, thermal, mechanical, Recorder(plan.duration_s, None))
    cold = {k: np.full(len(v), plan.initial_K) for k, v in thermal.coupling_temperatures().items()
            if k in COUPLING_COMPONENTS}
    session.start(session.solve(cold, plan.friction_load_N, session.position, "cold", plan.initial_K))
    # libcosim's first step solves the mechanics once more with the initial temperatures (Jacobi:
    # the thermal outputs of a step reach the mechanics after it)
    session.solve(cold, plan.friction_load_N, session.position, "cold (Jacobi's first step)", plan.initial_K)
    times = plan.exchange_times(scenario.exchange_steps)
    for t0, t1 in itertools.pairwise(times):
        session.advance(t0, t1)
    sensors = thermal.outputs()
    step = times[1] - times[0]
    thermal.set_inputs(session.curve, plan.ambient_K)
    thermal.step(plan.duration_s, step)
    last = session.last.state
    return {"sensors_K": {k: float(sensors[k]) for k in SENSORS}, "displacement_m": last.displacement_m,
            "preload_force_N": last.preload_force_N, "nut_friction_torque_Nm": last.nut_friction_torque_Nm}


MECHANICAL_KEPT = ("displacement_m", "preload_force_N", "nut_friction_torque_Nm")
FMI_METHODS = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step", "terminate",
               "get_real", "set_real", "get_integer", "set_integer", "get_boolean", "set_boolean", "get_string",
               "set_string", "get_float64", "set_float64", "get_int32", "set_int32", "get_int64", "set_int64",
               "get_uint64", "set_uint64", "direct_get_real", "direct_set_real")
"""The slave methods an FMI call reaches: pythonfmu / pythonfmu3's, and the native loader's direct
Real gets and sets (``ballscrew_slave.native_calls``), one call each (a direct call the slave declines is
made again through the library: two, which a valid run never has)."""


def _leaf_slave_classes() -> list[type]:
    """The FMU slave classes loaded in this process (the most derived subclasses of the pythonfmu bases)."""
    bases = []
    for module, name in (("pythonfmu", "Fmi2Slave"), ("pythonfmu3", "Fmi3Slave")):
        try:
            bases.append(getattr(__import__(module), name))
        except ImportError:
            pass
    leaves, todo, seen = [], list(bases), set()
    while todo:
        cls = todo.pop()
        if cls in seen:   # a slave class derives from the base through two paths (front end + base)
            continue
        seen.add(cls)
        subs = cls.__subclasses__()
        todo.extend(subs)
        if not subs and cls not in bases:
            leaves.append(cls)
    return leaves


def _wrap(owner, name: str, counter: dict, key: str) -> None:
    original = getattr(owner, name)

    def counted(*args, **kwargs):
        counter[key] = counter.get(key, 0) + 1
        return original(*args, **kwargs)

    setattr(owner, name, counted)


def instrument() -> dict:
    """Count, from now on, every ``MechanicalModel.solve`` (the package's and every FMU's vendored
    copy) and every FMI call reaching a slave loaded in this process (per slave class)."""
    counts: dict = {"solves": {}, "fmi_calls": {}}
    models = [m for name, m in sys.modules.items() if name.endswith("ballscrew_mechanical.model")]
    for module in models:
        _wrap(module.MechanicalModel, "solve", counts["solves"], "solve")
    for cls in _leaf_slave_classes():
        for method in FMI_METHODS:
            if hasattr(cls, method):
                _wrap(cls, method, counts["fmi_calls"], cls.__name__)
                _wrap(cls, method, counts.setdefault("by_method", {}), f"{cls.__name__}.{method}")
    return counts


def exchange_io_s(way: str, path: Path, repeats: int = 300) -> float:
    """Mean time [s] of the FMI calls that move one exchange's data (FMU ways; no step, no solve).

    The mechanical outputs are read from one solved state (reading them again solves nothing); its
    inputs are set in a second loop, after the reads (a set marks the model for a solve)."""
    from ballscrew_cosim.coupling.sides import make_sides
    from ballscrew_cosim.fmi.variables import ball_variables, curve_variable
    from ballscrew_rig.friction_curve import FrictionCurve

    scenario = uh_scenario(path, 2, duration_s=120.0).with_fmi_version(FMI_VERSION[way])
    thermal, mechanical, _ = make_sides(scenario, "fmu")
    try:
        curve = FrictionCurve.measured(scenario.rig_data)
        get_results = mechanical.instance.real_getter(
            [curve_variable("torque", len(curve.torques_Nm))] + ball_variables(scenario.rig_data.balls_total))
        mechanical.solve()
        position_m, ambient_K = scenario.load_case_nut_positions_m[1], scenario.ambient_K  # not per call:
        start = time.perf_counter()                    # the scenario's properties are no FMI I/O
        for _ in range(repeats):
            temperatures = thermal.coupling_temperatures()
            get_results()
            thermal.set_inputs(curve, ambient_K)
        reads = time.perf_counter() - start
        start = time.perf_counter()
        for _ in range(repeats):
            mechanical.set_inputs(temperatures, 0.0, 0.0, position_m, ambient_K)
        return (reads + time.perf_counter() - start) / repeats
    finally:
        thermal.close()
        mechanical.close()


def one(way: str, path: Path, steps: int, fmu_dir: Path, duration_s: float | None = None) -> dict:
    """Wall time of one way [s] (run in this process), its mechanical solves, FMI calls and kept values.

    A 120 s warm-up run first imports everything and compiles the thermal model's numba kernels
    (libcosim unpacks the FMUs into a fresh folder each run, so their on-disk kernel cache never
    hits); then the FMUs' pools of built models are emptied, so the timed run builds its models
    like the in-process one does, all three from the same (already parsed) rig.
    """
    from ballscrew_cosim.fmi.build import build_fmus

    fmus = build_fmus(fmu_dir)
    warm = uh_scenario(path, 2, duration_s=120.0)
    _run(way, warm, fmus)
    _empty_model_pools()
    scenario = uh_scenario(path, steps, duration_s)
    scenario._rig = warm.rig_data  # the same rig object, as the FMUs reuse theirs (per-rig caches alike)
    counts = instrument()
    start = time.perf_counter()
    kept = _run(way, scenario, fmus)
    seconds = time.perf_counter() - start
    return {"seconds": seconds, "solves": counts["solves"].get("solve", 0), "fmi_calls": counts["fmi_calls"],
            "fmi_calls_by_method": counts.get("by_method", {}),
            "kept": kept}


INTERLEAVED_WAYS = ("inprocess", "fmu", "fmu3")


def interleaved(path: Path, steps: int, fmu_dir: Path, rounds: int) -> dict[str, list[float]]:
    """Wall times [s] of ``rounds`` runs of each of :data:`INTERLEAVED_WAYS`, all in this process and
    alternating (one run of each way per round, the order reversed every other round), after one
    warm-up run of each; the pools of built models emptied before every run as in :func:`one`.

    The ways of a round run within about 4 s of each other, so a drift of the machine's speed
    between minutes cancels in each round's ratio (the fresh-process rounds are 40 s apart)."""
    from ballscrew_cosim.fmi.build import build_fmus

    fmus = build_fmus(fmu_dir)
    warm = uh_scenario(path, 2, duration_s=120.0)
    for way in INTERLEAVED_WAYS:
        _run(way, warm, fmus)
    scenario = uh_scenario(path, steps)
    scenario._rig = warm.rig_data
    times: dict[str, list[float]] = {way: [] for way in INTERLEAVED_WAYS}
    for r in range(rounds):
        for way in (INTERLEAVED_WAYS if r % 2 == 0 else INTERLEAVED_WAYS[::-1]):
            _empty_model_pools()
            start = time.perf_counter()
            _run(way, scenario, fmus)
            times[way].append(time.perf_counter() - start)
    return times


def _empty_model_pools() -> None:
    """Empty the FMUs' pools of built models (vendored adapter modules), so a run builds its models
    like the in-process one does."""
    pools = {".ballscrew_thermal.fmu_adapter": "_MODEL_POOL", ".ballscrew_mechanical.fmu_adapter": "_PRISTINE_MODELS"}
    for name, module in list(sys.modules.items()):
        for suffix, pool in pools.items():
            if name.endswith(suffix) and "_src." in name:
                getattr(module, pool).clear()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "wzl_500rpm_nuh.yaml"))
    parser.add_argument("--steps", type=int, default=180)
    parser.add_argument("--repeats", type=int, default=1, help="runs of each way; the best is kept (default 1)")
    parser.add_argument("--fmus", default=str(ROOT / "fmus"), help="FMU folder of the libcosim way (default: fmus)")
    parser.add_argument("--interleave", type=int, default=0, metavar="N",
                        help="also N rounds of the in-process and FMU ways alternating in one process (default 0)")
    parser.add_argument("--one", choices=WAYS, help=argparse.SUPPRESS)
    parser.add_argument("--interleaved-only", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--duration", type=float, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.interleaved_only:
        print(json.dumps(interleaved(Path(args.scenario), args.steps, Path(args.fmus), args.interleaved_only)))
        return 0
    if args.one:
        out = one(args.one, Path(args.scenario), args.steps, Path(args.fmus), args.duration)
        if args.one in FMI_VERSION:
            out["exchange_io_s"] = exchange_io_s(args.one, Path(args.scenario))
        print(json.dumps(out))
        return 0
    from ballscrew_cosim.coupling.fmu_parameters import scenario_rig_file
    from ballscrew_cosim.fmi.backend import fmu_dir_for
    from ballscrew_cosim.fmi.build import build_fmus

    build_fmus(Path(args.fmus))  # once, outside the timings (and those of the master's FMU ways:)
    rig_file = scenario_rig_file(uh_scenario(Path(args.scenario), args.steps))
    for version in FMI_VERSION.values():
        build_fmus(fmu_dir_for(rig_file), rig_path=rig_file, fmi_version=version)
    times: dict[str, list[float]] = {way: [] for way in WAYS}
    work: dict[str, dict] = {}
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
            work[way] = result
            if way in io:
                io[way].append(result["exchange_io_s"])
            print(f"{way}: {times[way][-1]:.2f} s, {result['solves']} mechanical solves, FMI calls "
                  f"{result['fmi_calls'] or 'none'}", file=sys.stderr)
    if args.interleave:
        proc = subprocess.run([sys.executable, __file__, "--interleaved-only", str(args.interleave), "--scenario",
                               args.scenario, "--steps", str(args.steps), "--fmus", args.fmus], capture_output=True,
                              text=True, env=env, check=False)
        if proc.returncode != 0:
            print(proc.stderr[-3000:], file=sys.stderr)
            return 1
        together = json.loads(proc.stdout.strip().splitlines()[-1])
        for way in FMI_VERSION:
            print(f"{way} / inprocess, interleaved in one process: "
                  f"{', '.join(f'{f / i:.3f}' for f, i in zip(together[way], together['inprocess']))}", file=sys.stderr)
        paired_together = {f"ratio_{way}_interleaved": round(statistics.median(
            f / i for f, i in zip(together[way], together["inprocess"])), 3) for way in FMI_VERSION}
    else:
        paired_together = {}
    failures = _unequal_work(work)
    for line in failures:
        print("FAIL: " + line, file=sys.stderr)
    best = {way: min(t) for way, t in times.items()}
    # the machine's speed drifts between minutes (+-20 % on this shared host): the ratio of each
    # round's runs, made one right after the other, and the median of the rounds' ratios
    paired = {f"ratio_{way}_median": round(statistics.median(f / i for f, i in zip(times[way], times["inprocess"])), 3)
              for way in FMI_VERSION}
    print(json.dumps({"uh_fmu_s": round(best["fmu"], 3), "uh_fmu3_s": round(best["fmu3"], 3),
                      "uh_inprocess_s": round(best["inprocess"], 3),
                      "ratio": round(best["fmu"] / best["inprocess"], 3),
                      "ratio_fmu3_fmu2": round(best["fmu3"] / best["fmu"], 3), **paired, **paired_together,
                      "libcosim_s": round(best["libcosim"], 3),
                      "exchange_io_fmu_us": round(min(io["fmu"]) * 1e6), "exchange_io_fmu3_us": round(min(io["fmu3"]) * 1e6),
                      "mechanical_solves": {w: r["solves"] for w, r in work.items()},
                      "fmi_calls": {w: sum(r["fmi_calls"].values()) for w, r in work.items()},
                      "equal_work": not failures}))
    return 1 if failures else 0


def _unequal_work(work: dict[str, dict]) -> list[str]:
    """Why the ways did not do the same work: other solve counts, or kept values apart by > 1e-9."""
    ref_way = "libcosim" if "libcosim" in work else next(iter(work))
    ref = work[ref_way]
    out = []
    for way, r in work.items():
        if r["solves"] != ref["solves"]:
            out.append(f"{way}: {r['solves']} mechanical solves, {ref_way}: {ref['solves']}")
        a = [*r["kept"]["sensors_K"].values(), *(r["kept"][k] for k in MECHANICAL_KEPT)]
        b = [*ref["kept"]["sensors_K"].values(), *(ref["kept"][k] for k in MECHANICAL_KEPT)]
        bad = [i for i, (x, y) in enumerate(zip(a, b)) if abs(x - y) > 1e-9 * max(abs(x), abs(y), 1e-12)]
        if bad:
            out.append(f"{way}: kept values differ from {ref_way}'s beyond 1e-9 relative (first at index {bad[0]}: "
                       f"{a[bad[0]]!r} against {b[bad[0]]!r})")
    return out


if __name__ == "__main__":
    sys.exit(main())
