"""``ballscrew regress SUITE``: run every scenario of a suite, compare each with its stored
reference by :mod:`.compare`'s rules, and write one JUnit file and one HTML summary.

The runs are the sweep's tasks (:func:`ballscrew_cosim.sweep.execute_run`) on the sweep's Dask
cluster (:func:`ballscrew_cosim.calibration.dask_cluster.dask_client`: a local cluster, or
``--scheduler``), or in this process with ``serial``. ``update`` re-baselines: each run's files
replace its reference folder, with ``baseline.json`` saying which version wrote it and when.
"""
from __future__ import annotations

import datetime as dt
import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from ballscrew_rig import UserInputError, load_yaml_mapping

from .compare import Comparison, compare_sets
from .html import compare_body, esc, page, table, write_page
from .inputs import SUMMARY, load_results
from .junit import error_suite, suite_element, write_junit
from .suite import BASELINE_FILE, Suite
from .tolerances import load_tolerances


@dataclass
class CaseOutcome:
    case: str
    status: str                        # "ok" (ran), or the run's failure status
    message: str = ""
    comparison: Comparison | None = None
    task_wall_s: float = 0.0

    @property
    def passed(self) -> bool:
        return self.status == "ok" and (self.comparison is None or self.comparison.passed)


@dataclass
class RegressResult:
    suite: str
    outcomes: list[CaseOutcome]
    wall_time_s: float
    workers: int
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(o.passed for o in self.outcomes)


def run_text(path: Path) -> tuple[str, str, int]:
    """The scenario (validated) as a sweep task takes it: its text with ``rig: rig.yaml``, the rig's
    text, and the FMI version it asks for."""
    from ..scenario import load_scenario

    scenario = load_scenario(path)
    raw = load_yaml_mapping(path, "scenario")
    raw["rig"] = "rig.yaml"
    if scenario.rig_overlay_path is not None:
        raw["rig_overlay"] = str(scenario.rig_overlay_path)
    return (yaml.safe_dump(raw, sort_keys=False, allow_unicode=True), scenario.rig_path.read_text(encoding="utf-8"),
            scenario.fmu.fmi_version)


def _check_references(suite: Suite) -> None:
    missing = [c for c in suite.scenarios if not (suite.reference(c) / SUMMARY).is_file()]
    if missing:
        raise UserInputError(f"suite '{suite.name}': no reference results for {', '.join(missing)} (looked in "
                             f"'{suite.references}'); allowed: a reference folder per scenario, written by "
                             "ballscrew regress --update")


def _execute(tasks: dict[str, tuple[str, str, int]], backend: str, serial: bool, scheduler: str | None,
             workers: int | None) -> tuple[list[dict[str, Any]], int]:
    """Run every task; returns the task results and the number of workers."""
    from ..sweep.run import execute_run

    if backend == "fmu":
        from ..fmi.backend import default_fmu_dir
        from ..fmi.build import build_fmus

        for version in sorted({version for _, _, version in tasks.values()}):
            build_fmus(default_fmu_dir(), fmi_version=version)   # once, before the workers look for them
    if serial:
        return [execute_run(case, s, r, backend, True) for case, (s, r, _) in tasks.items()], 1
    from distributed import as_completed

    from ..calibration.dask_cluster import dask_client

    with dask_client(scheduler, workers) as client:
        n = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})))
        futures = [client.submit(execute_run, case, s, r, backend, True, key=f"ballscrew-regress-{case}-{time.time_ns()}",
                                 pure=False, retries=1) for case, (s, r, _) in tasks.items()]
        return [_result_or_error(f) for f in as_completed(futures)], n


def _result_or_error(future: Any) -> dict[str, Any]:
    """A task's result, or an error record when the task itself failed (e.g. its workers died)."""
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - one lost run is that run's error, not the suite's
        case = future.key.removeprefix("ballscrew-regress-").rsplit("-", 1)[0]
        return {"run_id": case, "status": "error", "message": f"{type(exc).__name__}: {exc}", "summary": None,
                "files": {}}


REFERENCE_SKIPS = frozenset({"report.html"})
"""Run files a reference folder does not keep: the page is made from the others (``ballscrew report``)
and changes with every run (wall time), so it would only fill the reference's diffs."""


def _store(result: dict[str, Any], folder: Path, skip: frozenset[str] = frozenset()) -> None:
    """A task's files (but ``skip``) and summary into ``folder`` (replaced as a whole)."""
    tmp = folder.with_name(f".{folder.name}.partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name, data in result["files"].items():
        if name in skip:
            continue
        (tmp / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp / name).write_bytes(data)
    (tmp / SUMMARY).write_text(json.dumps(result["summary"], indent=2) + "\n", encoding="utf-8")
    shutil.rmtree(folder, ignore_errors=True)
    tmp.rename(folder)


def _baseline(suite: Suite, case: str, backend: str) -> dict[str, Any]:
    from ..version import __version__

    return {"ballscrew_cosim": __version__, "written_utc": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "scenario_file": str(suite.scenarios[case].relative_to(suite.base_dir)
                                 if suite.scenarios[case].is_relative_to(suite.base_dir) else suite.scenarios[case]),
            "backend": backend, "written_by": "ballscrew regress --update"}


def run_suite(suite: Suite, out_dir: Path, *, backend: str | None = None, serial: bool = False,
              scheduler: str | None = None, workers: int | None = None, update: bool = False,
              tolerance_files: list[Path] = ()) -> RegressResult:
    """Run, compare (or with ``update`` re-baseline) every scenario of ``suite``; outputs in ``out_dir``.

    Raises
    ------
    UserInputError
        A bad scenario, tolerance file or missing reference, before anything runs.
    """
    t0 = time.perf_counter()
    backend = backend or suite.backend
    tasks = {case: run_text(path) for case, path in suite.scenarios.items()}
    tol = load_tolerances(([suite.tolerances] if suite.tolerances else []) + list(tolerance_files))
    if not update:
        _check_references(suite)
    results, n_workers = _execute(tasks, backend, serial, scheduler, workers)
    outcomes = []
    for res in sorted(results, key=lambda r: list(tasks).index(r["run_id"])):
        case = res["run_id"]
        outcome = CaseOutcome(case, res["status"], res.get("message", ""), task_wall_s=res.get("task_wall_s", 0.0))
        outcomes.append(outcome)
        if res["status"] != "ok":
            continue
        _store(res, out_dir / "runs" / case)
        if update:
            _store(res, suite.reference(case), skip=REFERENCE_SKIPS)
            (suite.reference(case) / BASELINE_FILE).write_text(json.dumps(_baseline(suite, case, backend), indent=2)
                                                               + "\n", encoding="utf-8")
        else:
            outcome.comparison = compare_sets(load_results(suite.reference(case), "reference"),
                                              load_results(out_dir / "runs" / case, "candidate"), tol)
    result = RegressResult(suite.name, outcomes, time.perf_counter() - t0, n_workers)
    if not update:
        result.files = write_outputs(result, out_dir)
    return result


def write_outputs(result: RegressResult, out_dir: Path) -> dict[str, Path]:
    """``junit.xml`` (one testsuite per scenario), ``regress.html`` and ``regress.json`` in ``out_dir``."""
    suites = [suite_element(o.comparison, name=o.case, time_s=o.task_wall_s) if o.comparison is not None
              else error_suite(o.case, f"{o.status}: {o.message}") for o in result.outcomes]
    junit = write_junit(out_dir / "junit.xml", suites, name=result.suite)
    rows = [[o.case, "ok" if o.passed else "FAIL", o.status,
             f"{len(o.comparison.failures)} of {len(o.comparison.results)}" if o.comparison else "-",
             (f"{o.task_wall_s:.1f}", o.task_wall_s), o.message] for o in result.outcomes]
    body = [f"<h1>Regression suite {esc(result.suite)}</h1>",
            (f'<div class="box {"ok" if result.passed else ""}">{sum(o.passed for o in result.outcomes)} of '
            f"{len(result.outcomes)} scenarios inside the tolerances ({result.wall_time_s:.1f} s, "
            f"{result.workers} worker(s)).</div>"),
            table(("scenario", "verdict", "run", "quantities outside", "run time [s]", "message"), rows, "cases")]
    body += [compare_body(o.comparison, level=2) for o in result.outcomes if o.comparison is not None]
    html_path = write_page(out_dir / "regress.html", page(f"regress {result.suite}", "\n".join(body)))
    summary = {"suite": result.suite, "passed": result.passed, "wall_time_s": result.wall_time_s,
               "workers": result.workers,
               "cases": [{"case": o.case, "passed": o.passed, "status": o.status, "message": o.message,
                          "failures": [r.key for r in o.comparison.failures] if o.comparison else None}
                         for o in result.outcomes]}
    json_path = out_dir / "regress.json"
    json_path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return {"junit": junit, "html": html_path, "json": json_path}
