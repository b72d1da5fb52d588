"""The ``compare``, ``regress`` and ``report`` commands of ``ballscrew`` (registered by
:func:`add_commands`; exit codes as the rest of the CLI: 0 inside the tolerances, 1 outside or a run
failed, 2 unreadable or mismatched inputs)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ballscrew_rig import UserInputError
from ballscrew_rig.vocabulary import BACKENDS, DEFAULT_BACKEND

from ..output_folder import output_file_path as output_path

EXIT_OK, EXIT_OUTSIDE = 0, 1


def _cmd_compare(args: argparse.Namespace) -> int:
    from .compare import compare_paths
    from .formats import format_table, to_json
    from .html import compare_page, write_page
    from .junit import suite_element, write_junit

    outputs = {opt: output_path(f"--{opt}", getattr(args, opt)) for opt in ("json", "junit", "html")
               if getattr(args, opt)}
    cmp = compare_paths(args.reference, args.candidate, tolerance_files=args.tolerances or [],
                        check_scenario=not args.any_scenario)
    print(format_table(cmp, everything=not args.failures_only))
    if "json" in outputs:
        write_page(outputs["json"], to_json(cmp) + "\n")
    if "junit" in outputs:
        write_junit(outputs["junit"], [suite_element(cmp)], name="ballscrew compare")
    if "html" in outputs:
        write_page(outputs["html"], compare_page(cmp))
    return EXIT_OK if cmp.passed else EXIT_OUTSIDE


def _cmd_regress(args: argparse.Namespace) -> int:
    from .regress import run_suite
    from .suite import load_suite

    if args.workers is not None and args.workers < 1:
        raise UserInputError(f"--workers {args.workers}; allowed: an integer >= 1")
    suite = load_suite(args.suite)
    out = Path(args.out) if args.out else Path("results") / f"regress_{suite.name}"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserInputError(f"--out '{out}' cannot be created ({exc.strerror}); allowed: a writable folder") from None
    res = run_suite(suite, out, backend=args.backend, serial=args.serial, scheduler=args.scheduler,
                    workers=args.workers, update=args.update, tolerance_files=args.tolerances or [])
    for o in res.outcomes:
        if args.update:
            verdict = f"reference written to {suite.reference(o.case)}" if o.status == "ok" else f"{o.status}: {o.message}"
        elif o.comparison is not None:
            n = len(o.comparison.failures)
            verdict = "ok" if n == 0 else f"FAIL: {n} quantities outside ({', '.join(r.key for r in o.comparison.failures[:5])})"
        else:
            verdict = f"{o.status}: {o.message}"
        print(f"{o.case}: {verdict}")
    files = "; ".join(f"{k} {v}" for k, v in res.files.items())
    print(f"{len(res.outcomes)} scenarios in {res.wall_time_s:.1f} s ({res.workers} worker(s))" + (f"; {files}" if files else ""))
    if not res.passed:
        print(f"regress: {sum(not o.passed for o in res.outcomes)} scenario(s) outside the tolerances or failed",
              file=sys.stderr)
    return EXIT_OK if res.passed else EXIT_OUTSIDE


def _cmd_report(args: argparse.Namespace) -> int:
    from .report import write_report

    print(f"wrote {write_report(Path(args.folder))}")
    return EXIT_OK


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``compare``, ``regress`` and ``report`` to the ``ballscrew`` subcommands."""
    p = sub.add_parser("compare", help="compare two results (folders, summary.json or CSV files) within tolerances; "
                       "exit 0 inside, 1 outside, 2 not comparable")
    p.add_argument("reference", metavar="REFERENCE")
    p.add_argument("candidate", metavar="CANDIDATE")
    p.add_argument("--tolerances", action="append", metavar="FILE",
                   help="tolerance YAML over the defaults (repeatable; later files win; see docs/ci.md)")
    p.add_argument("--json", metavar="FILE", help="write the comparison as JSON")
    p.add_argument("--junit", metavar="FILE", help="write JUnit XML: one test case per quantity")
    p.add_argument("--html", metavar="FILE", help="write a self-contained HTML page with an overlay of each failing series")
    p.add_argument("--failures-only", action="store_true", help="print only the quantities outside the tolerances")
    p.add_argument("--any-scenario", action="store_true", help="compare results of different scenarios")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("regress", help="run a suite of scenarios and compare each with its stored reference; "
                       "JUnit XML and an HTML summary")
    p.add_argument("suite", metavar="SUITE", help="a suite folder (scenarios, reference/, tolerances.yaml) or suite YAML")
    p.add_argument("--out", help="output folder (default: results/regress_<suite name>)")
    p.add_argument("--update", action="store_true", help="re-baseline: write each run as its new reference")
    p.add_argument("--backend", choices=BACKENDS, help=f"how the scenarios run (default: the suite's, else {DEFAULT_BACKEND})")
    p.add_argument("--tolerances", action="append", metavar="FILE", help="tolerance YAML over the suite's (repeatable)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, help="workers of the local cluster (default: one per core)")
    p.add_argument("--serial", action="store_true", help="run in this process, one after the other (no Dask)")
    p.set_defaults(func=_cmd_regress)

    p = sub.add_parser("report", help="(re)write report.html of a run folder")
    p.add_argument("folder", metavar="FOLDER")
    p.set_defaults(func=_cmd_report)
