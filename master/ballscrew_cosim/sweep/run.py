"""``ballscrew sweep``: many runs of one base scenario on Dask, one results table, plots."""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml
from ballscrew_rig import UserInputError

from ..calibration.dask_cluster import dask_client
from ..run import write_json_atomically
from .config import PlannedRun, Sweep, load_sweep
from .folder import reusable_summary

__all__ = ["execute_run", "load_sweep", "run_sweep", "sweep_from_file", "write_plan"]

STATUS_OK = "ok"
RESULT_FILES = ("timeseries.csv", "exchanges.csv", "scenario.resolved.yaml")


def execute_run(run_id: str, scenario_text: str, rig_text: str, backend: str, report: bool = False) -> dict[str, Any]:
    """One run, as a Dask task (pure: its result depends on its arguments only).

    Returns
    -------
    dict
        ``status`` (``ok``, ``solver_failure``, ``input_error``, ``error``), ``message``,
        ``summary`` (the run's summary dict or None), ``files`` (name -> bytes of the result files),
        ``worker`` (host:pid) and ``task_wall_s``.
    """
    import socket

    from ballscrew_mechanical import ConvergenceError

    from ..coupling.protocol import SolverFailure
    from ..run import run_scenario

    t0 = time.perf_counter()
    out: dict[str, Any] = {"run_id": run_id, "status": STATUS_OK, "message": "", "summary": None, "files": {},
                           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    with tempfile.TemporaryDirectory(prefix=f"ballscrew_sweep_{run_id}_") as tmp:
        folder = Path(tmp)
        (folder / "scenario.yaml").write_text(scenario_text, encoding="utf-8")
        (folder / "rig.yaml").write_text(rig_text, encoding="utf-8")
        try:
            scenario = _load_run_scenario(folder / "scenario.yaml", rig_text)
            # a sweep's runs have no report.html (about 2 s each): the sweep folder gets one page for
            # all of them; a regression suite keeps each run's page (``report``)
            out["summary"] = run_scenario(scenario, folder / "out", backend=backend, progress=False, report=report)
        except (SolverFailure, ConvergenceError) as exc:
            out.update(status="solver_failure", message=str(exc))
        except UserInputError as exc:
            out.update(status="input_error", message=str(exc).replace(str(folder), "<run>"))
        except Exception as exc:  # noqa: BLE001 - one failed run must not stop the sweep
            out.update(status="error", message=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
        else:
            for p in sorted((folder / "out").rglob("*")):
                if p.is_file() and p.name != "summary.json":
                    out["files"][str(p.relative_to(folder / "out"))] = p.read_bytes()
            resolved = out["files"].get("scenario.resolved.yaml")
            if resolved is not None:   # this temporary folder's rig path -> the run folder's rig.yaml
                doc = yaml.safe_load(resolved)
                doc["rig"] = "rig.yaml"
                out["files"]["scenario.resolved.yaml"] = yaml.safe_dump(doc, sort_keys=False).encode("utf-8")
    out["task_wall_s"] = time.perf_counter() - t0
    return out


def _load_run_scenario(path: Path, rig_text: str) -> Any:
    """:func:`ballscrew_cosim.scenario.load_scenario` with the rig parsed once per content
    (:func:`ballscrew_cosim.sweep.config.rig_from_text`: parsing the rig file is a tenth of a short run)."""
    from ..scenario import Scenario, check_travel, read_input_file
    from .config import rig_from_text

    scenario = read_input_file(Scenario, path, "scenario")
    rig = rig_from_text(rig_text)
    scenario._rig = rig
    check_travel(scenario, rig, f"scenario '{path.name}'")
    return scenario


def run_sweep(sweep: Sweep, out_dir: Path | str, *, scheduler: str | None = None, workers: int | None = None,
              client: Any = None, executor: str = "dask", progress: bool = True, resume: bool = True,
              on_result: Callable[[dict], None] | None = None) -> dict[str, Any]:
    """Run every planned run not already done, then write the table and the plots.

    Parameters
    ----------
    sweep
        From :func:`ballscrew_cosim.sweep.config.load_sweep`.
    out_dir
        The sweep's folder (created; reused to resume).
    scheduler, workers, client
        A Dask scheduler address, the size of the LocalCluster started otherwise (default: one
        single-threaded worker per core), or a connected ``distributed.Client`` to use as is.
    executor
        ``"dask"`` or ``"serial"`` (every run in this process, in order; for tests and debugging).
    resume
        Skip runs whose ``summary.json`` exists (False: run everything again).
    on_result
        Called with each finished run's record (status, message, run_id) as it arrives.

    Returns
    -------
    dict
        What ``sweep_summary.json`` holds: counts, paths, wall time, workers.

    Notes
    -----
    Each run is one Dask task (:func:`execute_run`): it gets the run's resolved scenario and rig as
    text, runs :func:`ballscrew_cosim.run.run_scenario` in a temporary folder of the worker and returns
    the summary and the small result files. Workers hold no state between runs (new model objects per
    run; the only process-wide caches are pure functions such as the air table), so a run's numbers do
    not depend on which worker ran it or what it ran before. The client writes each run's files into
    ``OUT/runs/<run id>/`` (``summary.json`` last, atomically), so

    - a run whose ``summary.json`` exists is skipped (the run id is a content hash of the resolved
      scenario and rig, :func:`ballscrew_cosim.sweep.config.run_hash`): an interrupted sweep resumes;
    - a task lost with its worker is rescheduled by the Dask scheduler; a task that raised is retried
      (``retries``); a run that fails (solver failure, bad input) is recorded with its message and the
      others go on;
    - at most a few tasks per worker are in flight: client and scheduler memory do not grow with the
      sweep size.

    Outputs in ``OUT``: ``plan.csv`` (combination -> run id and axis values), ``sweep.resolved.yaml``,
    ``runs/<id>/`` (``scenario.yaml``, ``rig.yaml``, ``summary.json`` or ``failure.json``,
    ``timeseries.csv``, ``exchanges.csv``, ``scenario.resolved.yaml``), ``results.parquet`` and
    ``results.csv`` (one row per combination and load case, :mod:`ballscrew_cosim.sweep.report`),
    ``plots/*.png``, ``sweep_summary.json`` and ``report.html`` (:mod:`ballscrew_cosim.results.sweep_page`).
    """
    from ..files import reported_if_full

    out_dir = Path(out_dir)
    with _sweep_folder(out_dir, sweep, "runs"):  # two sweeps into one folder would mix their runs and table
        with reported_if_full(out_dir, "the runs finished so far are kept (a resume reuses them)"):
            return _run_sweep_locked(sweep, out_dir, scheduler=scheduler, workers=workers, client=client,
                                     executor=executor, progress=progress, resume=resume, on_result=on_result)


@contextmanager
def _sweep_folder(out_dir: Path, sweep: Sweep, subfolder: str = "") -> Iterator[None]:
    """Lock the sweep folder, check that it is (or can become) this sweep's, before any run, and create
    it (with ``subfolder``)."""
    from ..output_folder import FolderLock
    from .folder import check_sweep_folder

    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserInputError(f"output folder '{out_dir}' cannot be created ({exc.strerror}); "
                             "allowed: a writable folder path") from None
    with FolderLock(out_dir, "sweep"):
        check_sweep_folder(out_dir, sweep.identity())
        try:
            (out_dir / subfolder).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserInputError(f"output folder '{out_dir}' cannot be created ({exc.strerror}); "
                                 "allowed: a writable folder path") from None
        yield


def _run_sweep_locked(sweep: Sweep, out_dir: Path, *, scheduler: str | None, workers: int | None, client: Any,
                      executor: str, progress: bool, resume: bool,
                      on_result: Callable[[dict], None] | None) -> dict[str, Any]:
    if executor not in ("dask", "serial"):
        raise UserInputError(f"executor '{executor}'; allowed: 'dask' or 'serial'")
    t0 = time.perf_counter()
    _write_plan(sweep, out_dir)
    unique = sweep.unique_runs()
    records, todo = _reused(unique, out_dir, resume)
    planned = {run.run_id: run for run in todo}

    def store(result: dict[str, Any]) -> None:
        folder = out_dir / "runs" / result["run_id"]
        _write_inputs(planned[result["run_id"]], folder)     # as each run ends: no up-front cost per run
        rec = _store_result(folder, result)
        records[result["run_id"]] = rec
        if on_result is not None:
            on_result({"run_id": result["run_id"], "status": rec["status"], "message": rec["message"]})

    bar = _bar(len(unique), len(unique) - len(todo), sweep.name, progress)
    n_workers = 1
    try:
        if todo and sweep.spec.backend == "fmu":
            _build_fmus_for(todo)  # once, before the workers look for them
        if executor == "serial":
            for run in todo:
                store(execute_run(run.run_id, run.scenario_text, run.rig_text, sweep.spec.backend))
                _tick(bar)
        elif todo:
            if client is not None:
                n_workers = _run_on_dask(client, sweep, todo, store, bar)
            else:
                with dask_client(scheduler, workers) as c:
                    n_workers = _run_on_dask(c, sweep, todo, store, bar)
    finally:
        if bar is not None:
            bar.close()
    return _write_outcome(sweep, out_dir, records, ran=len(todo), executor=executor,
                          workers=n_workers if executor == "dask" else 1, t0=t0)


def _reused(unique: list[PlannedRun], out_dir: Path, resume: bool) -> tuple[dict[str, dict[str, Any]], list[PlannedRun]]:
    """The records of the runs whose sealed ``summary.json`` is reusable (with ``resume``), and the
    runs still to do."""
    records: dict[str, dict[str, Any]] = {}
    todo: list[PlannedRun] = []
    for run in unique:
        folder = out_dir / "runs" / run.run_id
        summary = reusable_summary(folder, run.run_id, run.axial_loads_N) if resume else None
        if summary is not None:
            records[run.run_id] = {"status": STATUS_OK, "message": "", "summary": summary, "reused": True}
        else:
            todo.append(run)
    return records, todo


def _write_outcome(sweep: Sweep, out_dir: Path, records: dict[str, dict[str, Any]], *, ran: int, executor: str,
                   workers: int, t0: float) -> dict[str, Any]:
    """The results table, the plots, ``sweep_summary.json`` and the sweep's report page."""
    from ..results.sweep_page import write_sweep_report
    from .report import build_table, write_plots, write_table

    unique = sweep.unique_runs()
    table = build_table(sweep, records)
    written = write_table(table, out_dir)
    plots = write_plots(sweep, table, out_dir / "plots") if sweep.spec.plots.enabled else []
    statuses = [records[r.run_id]["status"] for r in unique]
    failed = {r.run_id: records[r.run_id]["message"] for r in unique if records[r.run_id]["status"] != STATUS_OK}
    result = {
        "sweep": sweep.name,
        "combinations": len(sweep.runs),
        "runs": len(unique),
        "ran": ran,
        "reused": len(unique) - ran,
        "ok": statuses.count(STATUS_OK),
        "failed": len(failed),
        "failures": failed,
        "executor": executor,
        "workers": workers,
        "wall_time_s": time.perf_counter() - t0,
        "table": {k: str(v) for k, v in written.items()},
        "plots": [str(p) for p in plots],
    }
    write_json_atomically(out_dir / "sweep_summary.json", result)
    write_sweep_report(out_dir)  # from the files above: one page for the whole sweep
    return result


def sweep_from_file(path: Path | str, out_dir: Path | str | None = None, **kwargs: Any) -> dict[str, Any]:
    """:func:`load_sweep` then :func:`run_sweep` (default folder ``results/<sweep name>``)."""
    sweep = load_sweep(path)
    return run_sweep(sweep, Path(out_dir) if out_dir else Path("results") / sweep.name, **kwargs)


# -- Dask ------------------------------------------------------------------------------------
def _run_on_dask(client: Any, sweep: Sweep, todo: list[PlannedRun], store: Callable[[dict], None], bar: Any) -> int:
    """Submit the runs with a bounded window of tasks in flight; store each result as it arrives."""
    from distributed import as_completed

    n_workers = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})))
    window = max(8, 4 * n_workers)
    pending = iter(todo)
    backend, retries = sweep.spec.backend, sweep.spec.retries
    run_of: dict[str, str] = {}

    def submit(run: PlannedRun) -> Any:
        key = f"ballscrew-sweep-run-{run.run_id}"
        run_of[key] = run.run_id
        return client.submit(execute_run, run.run_id, run.scenario_text, run.rig_text, backend,
                             key=key, pure=True, retries=retries)

    first = [submit(r) for _, r in zip(range(window), pending)]
    queue = as_completed(first)
    for fut in queue:
        try:
            result = fut.result()
        except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after repeated worker deaths
            result = {"run_id": run_of[fut.key], "status": "error", "message": f"{type(exc).__name__}: {exc}",
                      "summary": None, "files": {}}
        fut.release()
        run_of.pop(fut.key, None)
        store(result)
        _tick(bar)
        nxt = next(pending, None)
        if nxt is not None:
            queue.add(submit(nxt))
    return n_workers


# -- files -----------------------------------------------------------------------------------
def write_plan(sweep: Sweep, out_dir: Path) -> None:
    """``ballscrew sweep --dry-run``: check the folder like a sweep (locked, this sweep's) and write the plan."""
    from ..files import reported_if_full

    with _sweep_folder(Path(out_dir), sweep), reported_if_full(out_dir, "the previous plan is kept"):
        _write_plan(sweep, Path(out_dir))


def _write_plan(sweep: Sweep, out_dir: Path) -> None:
    """Write `plan.csv` (combination -> run id, axis values) and `sweep.resolved.yaml` (with the plan's
    identity, :meth:`~ballscrew_cosim.sweep.config.Sweep.identity`) into `out_dir`, each whole."""
    import pandas as pd

    from ..files import atomic_path, write_text_umask

    rows = [{"combination": r.index, "run_id": r.run_id,
             **{k: _cell(v) for k, v in r.values.items()}} for r in sweep.runs]
    with atomic_path(out_dir / "plan.csv") as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False)
    resolved = {"sweep_file": str(sweep.path), "base": str(sweep.base_path), "sweep_id": sweep.identity(),
                **sweep.spec.model_dump(mode="json"), "runs": len(sweep.unique_runs())}
    write_text_umask(out_dir / "sweep.resolved.yaml", yaml.safe_dump(resolved, sort_keys=False))


def _build_fmus_for(todo: list[PlannedRun]) -> None:
    """Build the FMUs the runs need (their rig: backend ``fmu`` has no rig axes, so one rig; each FMI
    version they ask for) where the workers' :func:`ballscrew_cosim.coupling.fmu_sides.make_fmu_sides` looks."""
    from ..fmi.backend import fmu_dir_for
    from ..fmi.build import build_fmus

    with tempfile.TemporaryDirectory(prefix="ballscrew_sweep_fmus_") as tmp:
        rig_file = Path(tmp) / "rig.yaml"
        rig_file.write_text(todo[0].rig_text, encoding="utf-8")
        for fmi_version in sorted({run.fmi_version for run in todo}):
            build_fmus(fmu_dir_for(rig_file), rig_path=rig_file, fmi_version=fmi_version)


def _write_inputs(run: PlannedRun, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "failure.json").unlink(missing_ok=True)
    _write_if_changed(folder / "scenario.yaml", run.scenario_text)
    _write_if_changed(folder / "rig.yaml", run.rig_text)


def _write_if_changed(path: Path, text: str) -> None:
    from ..files import write_text_umask

    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        write_text_umask(path, text)


def _store_result(folder: Path, result: dict[str, Any]) -> dict[str, Any]:
    """Write one run's files (each whole; its sealed ``summary.json`` last) or its ``failure.json``."""
    from ..files import write_bytes_umask
    from .folder import seal_summary

    folder.mkdir(parents=True, exist_ok=True)
    status, message = result.get("status", "error"), result.get("message", "")
    if status == STATUS_OK:
        for name, data in result.get("files", {}).items():
            target = folder / name
            target.parent.mkdir(parents=True, exist_ok=True)
            write_bytes_umask(target, data)
        summary = seal_summary({**result["summary"], "sweep_worker": result.get("worker", "")}, result["run_id"])
        write_json_atomically(folder / "summary.json", summary)
        (folder / "failure.json").unlink(missing_ok=True)
        return {"status": status, "message": "", "summary": summary, "reused": False}
    (folder / "summary.json").unlink(missing_ok=True)
    failure = {k: result.get(k) for k in ("run_id", "status", "message", "worker", "task_wall_s", "traceback")
               if result.get(k) is not None}
    write_json_atomically(folder / "failure.json", failure)
    return {"status": status, "message": message, "summary": None, "reused": False}


def _cell(value: Any) -> Any:
    return json.dumps(value, separators=(",", ":")) if isinstance(value, (dict, list)) else value


def _bar(total: int, done: int, name: str, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="run", desc=f"sweep {name}", file=sys.stderr, leave=True)


def _tick(bar: Any) -> None:
    if bar is not None:
        bar.update(1)
