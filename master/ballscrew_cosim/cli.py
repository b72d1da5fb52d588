"""The ``ballscrew`` command line: one subcommand per job, driven by scenario YAML files.

Exit codes: 0 success, 1 solver failure (with its message), 2 user mistake (one message naming
the key, the value and what is allowed; never a traceback), 130 interrupted by Ctrl-C (SIGINT) or
SIGTERM (one line; a run leaves no partial output folder).
"""
from __future__ import annotations

import os

from .blas_threads import BLAS_THREAD_VARIABLES

# One scenario runs on one BLAS thread (.blas_threads says why): set before NumPy loads; a user's
# own setting wins.
for _var in BLAS_THREAD_VARIABLES:
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Sequence  # noqa: E402

from ballscrew_rig import UserInputError, load_rig  # noqa: E402
from ballscrew_rig.vocabulary import BACKENDS, DEFAULT_BACKEND, FMI_VERSIONS, Backend  # noqa: E402

EXIT_OK, EXIT_SOLVER_FAILURE, EXIT_USER_ERROR, EXIT_INTERRUPTED = 0, 1, 2, 130

CONVERGENCE_BACKEND: Backend = "inprocess"
"""``ballscrew convergence --backend`` default: the model objects in-process; a study is about ten
runs of one scenario, the numbers are the FMUs' and the FMU overhead buys nothing there."""

# At import, not in main(): Dask's worker processes import this module again (multiprocessing spawn
# runs the console script as __mp_main__), and a relaunched tracker may be theirs.
from .interrupts import quiet_resource_tracker  # noqa: E402

quiet_resource_tracker()


def _output_file(option: str, value: str) -> Path:
    from .output_folder import output_file_path

    return output_file_path(option, value)


def _output_folder(option: str, value: str | None) -> Path | None:
    """A folder the command will write (created if missing): it must not be a file."""
    if value is None:
        return None
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise UserInputError(f"{option} '{value}' is a file, not a folder; allowed: a folder (created if missing)")
    return path


def _positive(option: str, value: float) -> float:
    """A tolerance or size option: a finite number > 0."""
    if not (math.isfinite(value) and value > 0):
        raise UserInputError(f"{option} {value}; allowed: a finite number > 0")
    return value


def _cmd_validate(args: argparse.Namespace) -> int:
    from .scenario import check_before_run, load_scenario

    for path in args.files:
        scenario = load_scenario(path)
        check_before_run(scenario)  # validate runs every check run runs
        cyc = scenario.cycle()
        lo, hi = cyc.position_range_m()
        print(f"{path}: OK  scenario '{scenario.name}', {scenario.duration_s:g} s, coupling "
              f"{scenario.coupling.method} ({scenario.exchange_steps} exchange step(s)), friction "
              f"{scenario.friction.source}, mapping {scenario.mapping.method}, nut {lo * 1e3:.1f}..{hi * 1e3:.1f} mm")
    return EXIT_OK


def _cmd_schema(args: argparse.Namespace) -> int:
    from .files import write_text_umask
    from .scenario import Scenario

    text = json.dumps(Scenario.model_json_schema(), indent=2)
    if args.output:
        path = _output_file("-o/--output", args.output)
        try:
            write_text_umask(path, text + "\n")  # all of it or, on a full disk, the previous file
        except OSError as exc:
            raise UserInputError(f"-o/--output '{args.output}' cannot be written ({exc.strerror}); "
                                 "allowed: a writable file path") from None
    else:
        print(text)
    return EXIT_OK


def _cmd_rig_info(args: argparse.Namespace) -> int:
    from ballscrew_rig.paths import resolve_rig_reference

    rig = load_rig(resolve_rig_reference(args.rig, Path.cwd()))
    steel = rig.steel
    print(f"{rig.name}  ({args.rig})")
    print(f"balls: {rig.nuts.test_nut.balls} test nut + {rig.nuts.counter_nut.balls} counter nut = {rig.balls_total}")
    th = rig.spindle.thread
    print(f"thread: d_m {th.nominal_diameter_m * 1e3:g} mm, lead {th.lead_m * 1e3:g} mm, helix angle "
          f"{th.helix_angle_rad * 180 / 3.141592653589793:.2f} deg, ball {th.ball_diameter_m * 1e3:g} mm")
    tr = rig.spindle.travel_region
    lo, hi = rig.nut_center_range_m()
    print(f"travel region: {tr.z_start_m * 1e3:g}..{tr.z_end_m * 1e3:g} mm in {tr.segments} segments of "
          f"{(tr.z_end_m - tr.z_start_m) / tr.segments * 1e3:g} mm; test-nut centre {lo * 1e3:.1f}..{hi * 1e3:.1f} mm")
    print(f"{'component':<24}{'mass [kg]':>12}{'heat cap. [J/K]':>18}{'free surface [m^2]':>20}")
    for name in rig.component_names():
        mass = rig.component_mass_kg(name)
        print(f"{name:<24}{mass:>12.3f}{mass * steel.specific_heat_J_kgK:>18.1f}"
              f"{rig.component_free_surface_m2(name):>20.4f}")
    n_assumed = sum(1 for s in rig.sources.values() if s.startswith("assumed"))
    print(f"{len(rig.sources)} values, {n_assumed} of them assumed (see the 'source' of each in the file)")
    return EXIT_OK


def _fmi_version(option: str, value: str) -> int:
    """The FMI version an option names (one of ``ballscrew_rig.vocabulary.FMI_VERSIONS``)."""
    allowed = {str(version): version for version in FMI_VERSIONS}
    if value not in allowed:
        raise UserInputError(f"{option} '{value}' is not an FMI version the FMUs are built for; allowed: "
                             f"{', '.join(allowed)}")
    return allowed[value]


def _cmd_build_fmus(args: argparse.Namespace) -> int:
    from ballscrew_rig.paths import resolve_rig_reference

    from .fmi.build import build_fmus
    from .files import reported_if_full

    fmi_version = _fmi_version("--fmi-version", args.fmi_version)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserInputError(f"--out '{args.out}' is a file; allowed: a folder (created if missing)")
    rig_path = resolve_rig_reference(args.rig, Path.cwd()) if args.rig else None
    if rig_path is not None:
        load_rig(rig_path)  # a bad rig file is a user mistake (exit 2), not a build failure
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserInputError(f"--out '{args.out}' cannot be created ({exc.strerror}); allowed: a writable "
                             "folder path") from None
    with reported_if_full(out, "the FMUs there are kept as they were"):
        built = build_fmus(out, force=args.force, rig_path=rig_path, fmi_version=fmi_version)
    for name, path in built.items():
        print(f"{name}: {path}")
    return EXIT_OK


def _cmd_run(args: argparse.Namespace) -> int:
    from .scenario import Scenario

    scenario = Scenario.from_file(args.scenario)
    if args.fmi_version is not None:
        version = _fmi_version("--fmi-version", args.fmi_version)
        if args.backend != "fmu":  # the one backend with FMUs
            raise UserInputError(f"--fmi-version {version} with --backend {args.backend}; allowed: "
                                 "--fmi-version only with --backend fmu (the in-process backend has no FMUs)")
        scenario = scenario.with_fmi_version(version)
    # the co-simulation (pandas, the FMI layer) loaded only for a scenario that will run: a mistake
    # in the file is reported without it
    from .run import default_output_folder, simulate, summary_text

    out = Path(args.out) if args.out else default_output_folder(scenario.name)
    result = simulate(scenario, args.backend, out=out, progress=not args.no_progress,
                      calibration_result=args.calibration_result)
    print(summary_text(result.summary.to_dict()))
    for w in (result.summary.uncertainty or {}).get("warnings", []):
        print(f"warning: {w}", file=sys.stderr)
    print(f"results in {out}/  (wall time {result.summary.wall_time_s:.1f} s)")
    return EXIT_OK


def _cmd_convergence(args: argparse.Namespace) -> int:
    from .convergence import convergence_study, default_study_folder, format_table, write_study
    from .output_folder import CONVERGENCE, OutputFolder
    from .scenario import load_scenario

    tol_um, tol_K = _positive("--tolerance-um", args.tolerance_um), _positive("--tolerance-K", args.tolerance_K)
    out = _output_folder("--out", args.out)
    scenario = load_scenario(args.scenario)
    try:
        exchanges = [int(x) for x in args.exchanges.split(",") if x.strip()]
    except ValueError:
        raise UserInputError(f"--exchanges '{args.exchanges}'; allowed: comma-separated integers >= 1, e.g. 5,10,20") from None
    if len(set(exchanges)) < 3 or min(exchanges) < 1:
        raise UserInputError(f"--exchanges '{args.exchanges}'; allowed: at least three different integers >= 1")
    if scenario.duration_s / max(exchanges) < scenario.thermal.time_increment_s:
        raise UserInputError(f"--exchanges '{args.exchanges}': {max(exchanges)} exchanges are shorter than "
                             f"thermal.time_increment_s = {scenario.thermal.time_increment_s}; allowed: at most "
                             f"{int(scenario.duration_s // scenario.thermal.time_increment_s)}")
    out = out or default_study_folder(scenario.name)
    with OutputFolder(out, CONVERGENCE) as folder:  # locked, checked and staged before the study
        study = convergence_study(scenario, exchanges, backend=args.backend, tol_um=tol_um, tol_K=tol_K)
        paths = folder.relocate(write_study(study, folder.staging))
        folder.commit()
    print(format_table(study))
    print(f"table and runs in {paths['json']}; plot {paths['png']}")
    return EXIT_OK


def _cmd_export_ssp(args: argparse.Namespace) -> int:
    from .scenario import load_scenario
    from .coupling.other_tools import export_ssp

    path = export_ssp(load_scenario(args.scenario), _output_file("-o/--output", args.output))
    print(f"wrote {path}")
    return EXIT_OK


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from .calibration.from_file import calibrate_from_file

    calibrate_from_file(Path(args.file), scheduler=args.scheduler, out_dir=_output_folder("--out", args.out),
                        resume=not args.no_resume)
    return EXIT_OK


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep.run import run_sweep, write_plan
    from .sweep.config import load_sweep

    out = _output_folder("--out", args.out)
    sweep = load_sweep(Path(args.sweep))
    out = out or Path("results") / sweep.name
    if args.workers is not None and args.workers < 1:
        raise UserInputError(f"--workers {args.workers}; allowed: an integer >= 1")
    if args.dry_run:
        write_plan(sweep, out)
        print(f"{args.sweep}: OK  {len(sweep.runs)} combinations, {len(sweep.unique_runs())} distinct runs; "
              f"plan in {out}/plan.csv")
        return EXIT_OK
    res = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers, resume=not args.no_resume,
                    progress=not args.no_progress)
    print(f"{res['runs']} runs: {res['ran']} ran, {res['reused']} reused, {res['failed']} failed "
          f"({res['workers']} worker(s), {res['wall_time_s']:.1f} s); table {res['table']['csv']}"
          + (f" and {res['table']['parquet']}" if str(res['table']['parquet']).endswith(".parquet") else
             f"; Parquet {res['table']['parquet']}") + f"; {_plots_note(sweep, res, out)}")
    for run_id, message in list(res["failures"].items())[:10]:
        print(f"failed run {run_id}: {message}", file=sys.stderr)
    return EXIT_SOLVER_FAILURE if res["failed"] else EXIT_OK


def _plots_note(sweep: object, res: dict, out: Path) -> str:
    """Where the plots are, or why there are none (a folder that was not written is not named)."""
    if res["plots"]:
        return f"{len(res['plots'])} plot(s) in {out}/plots/"
    if not sweep.spec.plots.enabled:
        return "no plots (plots.enabled: false)"
    return (f"no plots (no successful run has a load case of {sweep.plot_load_case_N():g} N, or no axis "
            "has two values)")


FMI_VERSION_METAVAR = "{" + ",".join(map(str, FMI_VERSIONS)) + "}"


def build_parser() -> argparse.ArgumentParser:
    """The ``ballscrew`` argument parser: every subcommand with its options."""
    from .results.cli import add_commands as add_results_commands  # compare, regress, report

    parser = argparse.ArgumentParser(prog="ballscrew", description=(
        "Thermo-mechanical FMI co-simulation of ball-screw drives (thermal FEM + beam/Hertz mechanics)."))
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_scenario_commands(sub)
    _add_build_commands(sub)
    _add_run_commands(sub)
    _add_study_commands(sub)
    add_results_commands(sub)
    return parser


def _add_scenario_commands(sub: argparse._SubParsersAction) -> None:
    """``validate``, ``schema`` and ``rig-info``: look at inputs, run nothing."""
    p = sub.add_parser("validate", help="check scenario files without running them")
    p.add_argument("files", nargs="+", metavar="SCENARIO.yaml")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("schema", help="print the JSON Schema of scenario files (for editors)")
    p.add_argument("-o", "--output", help="write to this file instead of stdout")
    p.set_defaults(func=_cmd_schema)

    p = sub.add_parser("rig-info", help="print masses, heat capacities and surfaces of a rig file")
    p.add_argument("rig", metavar="RIG", help="a shipped rig by name (wzl_test_rig) or a rig YAML file")
    p.set_defaults(func=_cmd_rig_info)


def _add_build_commands(sub: argparse._SubParsersAction) -> None:
    """``build-fmus`` and ``export-ssp``: the FMUs and an SSP package for other tools."""
    p = sub.add_parser("build-fmus", help="build fmus/BallScrewThermal.fmu and fmus/BallScrewMechanical.fmu "
                       "(FMI 3.0: fmus/fmi3/...)")
    p.add_argument("--out", default="fmus", help="output folder (default: fmus)")
    p.add_argument("--force", action="store_true", help="rebuild even if nothing changed")
    p.add_argument("--rig", help="rig the FMUs embed: a shipped rig by name or a rig YAML file (default: wzl_test_rig)")
    p.add_argument("--fmi-version", default="2", metavar=FMI_VERSION_METAVAR,
                   help="2: FMI 2.0 (default); 3: FMI 3.0 with Float64 arrays, into the output folder's fmi3/")
    p.set_defaults(func=_cmd_build_fmus)

    p = sub.add_parser("export-ssp", help="write an SSP package (both FMUs, connections, parameters)")
    p.add_argument("scenario", metavar="SCENARIO.yaml")
    p.add_argument("-o", "--output", required=True, metavar="FILE.ssp")
    p.set_defaults(func=_cmd_export_ssp)


def _add_run_commands(sub: argparse._SubParsersAction) -> None:
    """``run`` and ``convergence``: one scenario, once or with refined exchange steps."""
    p = sub.add_parser("run", help="run a scenario (coupling algorithm NUH, UH, iterative or adaptive) and write "
                       "results")
    p.add_argument("scenario", metavar="SCENARIO.yaml")
    p.add_argument("--out", help="output folder (default: results/<scenario name>)")
    p.add_argument("--backend", choices=BACKENDS, default=DEFAULT_BACKEND,
                   help="co-simulate the FMUs through FMPy (default) or the model objects in-process")
    p.add_argument("--fmi-version", metavar=FMI_VERSION_METAVAR,
                   help="FMI version of the FMUs (default: the scenario's fmu.fmi_version, else 2)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--calibration-result", metavar="RESULT.json",
                   help="result.json of a mechanical calibration: +/- 2 sigma bands of displacement and preload "
                        "per load case (the scenario's rig must carry the calibrated values: rig_overlay)")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("convergence", help="run a scenario with refined exchange steps and the iterative / adaptive "
                       "algorithms; observed order, Richardson limit, exchanges needed")
    p.add_argument("scenario", metavar="SCENARIO.yaml")
    p.add_argument("--exchanges", default="5,10,20,40", help="UH / iterative exchange counts (default 5,10,20,40)")
    p.add_argument("--tolerance-um", type=float, default=0.01, help="displacement tolerance [um] (default 0.01)")
    p.add_argument("--tolerance-K", type=float, default=0.01, help="sensor tolerance [K] (default 0.01)")
    p.add_argument("--backend", choices=BACKENDS, default=CONVERGENCE_BACKEND,
                   help="the model objects in-process (default) or the FMUs through FMPy")
    p.add_argument("--out", help="output folder (default: results/<scenario name>_convergence)")
    p.set_defaults(func=_cmd_convergence)


def _add_study_commands(sub: argparse._SubParsersAction) -> None:
    """``calibrate`` and ``sweep``: many runs on Dask."""
    p = sub.add_parser("calibrate", help="fit thermal parameters to sensor logs (particle swarm on Dask), or "
                       "mechanical ones to a cold load test (stage: mechanical; least squares)")
    p.add_argument("file", metavar="CALIBRATION.yaml")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--out", help="output folder")
    p.add_argument("--no-resume", action="store_true", help="ignore a checkpoint and start afresh")
    p.set_defaults(func=_cmd_calibrate)

    p = sub.add_parser("sweep", help="run a design study (axes over scenario and rig keys) on Dask; one results table")
    p.add_argument("sweep", metavar="SWEEP.yaml")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, help="workers of the local cluster (default: one per core)")
    p.add_argument("--out", help="output folder (default: results/<sweep name>)")
    p.add_argument("--no-resume", action="store_true", help="run every combination again, even those with results")
    p.add_argument("--dry-run", action="store_true", help="validate every combination and write the plan; run nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ballscrew``; returns the exit code."""
    from . import interrupts

    args = build_parser().parse_args(argv)
    interrupts.install()  # SIGINT and SIGTERM: KeyboardInterrupt between model calls, never inside one
    try:
        return args.func(args)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        return _interrupted()
    except Exception as exc:  # noqa: BLE001 - the boundary: one line, never a traceback
        return _failure(exc)


def _failure(exc: Exception) -> int:
    """The one line for an exception that reached the boundary: a full disk (exit 2, the file it hit),
    a solver failure (its message, exit 1) or an internal error (exit 1)."""
    from ballscrew_mechanical import ConvergenceError

    from . import interrupts
    from .coupling.protocol import SolverFailure
    from .files import is_no_space, no_space_error

    if interrupts.interrupted():  # a failure the signal caused (e.g. inside a library call)
        return _interrupted()
    if is_no_space(exc):
        print(f"error: {no_space_error(exc.filename or 'an output', exc, 'the output may be incomplete')}",
              file=sys.stderr)
        return EXIT_USER_ERROR
    if isinstance(exc, (SolverFailure, ConvergenceError)):
        print(f"solver failure: {exc}", file=sys.stderr)
    else:
        print(f"internal error: {type(exc).__name__}: {exc} (please report it; "
              f"BALLSCREW_TRACEBACK=1 shows where)", file=sys.stderr)
        if os.environ.get("BALLSCREW_TRACEBACK"):
            raise exc
    return EXIT_SOLVER_FAILURE


def _interrupted() -> int:
    from . import interrupts

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C while exiting: no traceback
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    print(f"interrupted ({interrupts.interrupted() or 'SIGINT'})", file=sys.stderr)
    return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
