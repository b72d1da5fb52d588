"""``ballscrew sweep`` as a careless or hostile user meets it (CLI subprocess): a base scenario with a
rig overlay, resume of damaged or foreign run summaries, a second sweep or a run's folder as the sweep
folder, damaged folder entries, sample axes, plot keys and the run-count limit.

The reference of each assertion is written next to it: a direct ``ballscrew run`` of the same
scenario (the numbers a sweep row must equal), the CLI contract (exit 0 / 1 / 2, one line on stderr,
never a traceback, nothing half-written), or arithmetic on the sweep file.
"""
from __future__ import annotations

import json
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from helpers.cache import private_cache
from helpers.sweep import write_base, write_sweep

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

BALLSCREW = str(Path(sys.executable).parent / "ballscrew")
HANG_BOUND_S = 900  # not a timing assertion: only the bound after which a hang counts as a failure
OVERLAY_PRELOAD_N = 3100.0
KEYS = ("displacement_cold_um", "displacement_warm_um", "preload_cold_N", "preload_warm_N")


def ballscrew(*args: str, cwd: Path | None = None, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([BALLSCREW, *args], capture_output=True, text=True, cwd=cwd, timeout=HANG_BOUND_S,
                          **kwargs)


def one_message(proc: subprocess.CompletedProcess, code: int, *words: str) -> str:
    """The CLI contract: exit ``code``, one line on stderr holding ``words``, no traceback."""
    assert "Traceback" not in proc.stderr, proc.stderr
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def sweep_cli(path: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return ballscrew("sweep", str(path), "--out", str(out), "--workers", "1", "--no-progress", *extra)


def overlay_sweep(folder: Path, backend: str) -> Path:
    """The tiny base scenario with ``rig_overlay`` (preload 3100 N), one combination."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "overlay.yaml").write_text(
        "overlay: {rig: wzl_test_rig, data: test}\n"
        f"values:\n  preload.force_N: {{value: {OVERLAY_PRELOAD_N}, source: 'calibrated: test'}}\n", encoding="utf-8")
    path = write_sweep(folder, {"backend": backend, "grid": {"ambient_degC": [20.0]}}, name="overlaid")
    base = yaml.safe_load((folder / "base.yaml").read_text())
    base["rig_overlay"] = "overlay.yaml"
    (folder / "base.yaml").write_text(yaml.safe_dump(base), encoding="utf-8")
    return path


# -- a base scenario with a rig overlay -------------------------------------------------------------

@pytest.mark.parametrize("backend", ["inprocess", "fmu"])
def test_sweep_of_an_overlay_scenario_equals_its_direct_run(tmp_path, backend, monkeypatch):
    monkeypatch.setenv("BALLSCREW_CACHE_DIR", str(private_cache(tmp_path / "cache")))  # kernels: the session's
    path = overlay_sweep(tmp_path, backend)
    proc = sweep_cli(path, tmp_path / "sweep")
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(tmp_path / "sweep" / "results.csv")
    assert (table["status"] == "ok").all(), table["message"].tolist()
    direct = ballscrew("run", str(tmp_path / "base.yaml"), "--backend", backend, "--no-progress",
                       "--out", str(tmp_path / "direct"))
    assert direct.returncode == 0, direct.stderr
    summary = json.loads((tmp_path / "direct" / "summary.json").read_text())
    for row, case in zip(table.to_dict("records"), summary["load_cases"]):
        for key in KEYS:  # the same scenario, the same code: equal to 1e-9 (tests/fmu equality bound)
            assert row[key] == pytest.approx(case[key], rel=1e-9, abs=1e-9), key
    # the overlay's preload is in the run's rig (the shipped rig says 2500 N)
    run_rig = next((tmp_path / "sweep" / "runs").iterdir()) / "rig.yaml"
    assert yaml.safe_load(run_rig.read_text())["preload"]["force_N"]["value"] == OVERLAY_PRELOAD_N


# -- resume --------------------------------------------------------------------------------------------

DAMAGES = ("empty", "other_run", "nan", "edited", "no_load_cases")
"""What a resume must not take for a run's result: each in a run of its own, so one resume checks all."""


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished sweep of one combination per damage and one more (ambient 20, 22 ... 30 degC), and
    its table."""
    folder = tmp_path_factory.mktemp("finished")
    path = write_sweep(folder, {"grid": {"ambient_degC": [20.0 + 2.0 * i for i in range(len(DAMAGES) + 1)]}})
    proc = sweep_cli(path, folder / "sweep")
    assert proc.returncode == 0, proc.stderr
    return path, folder / "sweep", pd.read_csv(folder / "sweep" / "results.csv")


def _damage(run_a: Path, run_b: Path, how: str) -> None:
    summary = run_a / "summary.json"
    if how == "empty":
        summary.write_text("{}")
    elif how == "other_run":
        shutil.copyfile(run_b / "summary.json", summary)
    elif how == "nan":
        doc = json.loads(summary.read_text())
        doc["load_cases"][0]["displacement_warm_um"] = float("nan")
        summary.write_text(json.dumps(doc))
    elif how == "edited":  # a valid, sealed-looking summary with one number changed
        doc = json.loads(summary.read_text())
        doc["load_cases"][0]["preload_warm_N"] += 100.0
        summary.write_text(json.dumps(doc))
    elif how == "no_load_cases":
        doc = json.loads(summary.read_text())
        doc["load_cases"] = doc["load_cases"][:1]
        summary.write_text(json.dumps(doc))


def test_resume_reruns_each_summary_that_is_not_that_runs(finished, tmp_path):
    """One resume of a sweep whose runs 1 to 5 each hold one kind of damaged summary (run 0 intact, the
    source of ``other_run``): the five run again, run 0 is reused. The runs are independent (each
    its own folder and summary), so this checks each damage as a resume with only it would."""
    path, done, before = finished
    out = tmp_path / "sweep"
    shutil.copytree(done, out)
    ids = list(pd.read_csv(out / "plan.csv")["run_id"])
    for rid, how in zip(ids[1:], DAMAGES, strict=True):
        _damage(out / "runs" / rid, out / "runs" / ids[0], how)
    proc = sweep_cli(path, out)
    assert proc.returncode == 0, proc.stderr
    assert f"{len(ids)} runs: {len(DAMAGES)} ran, 1 reused, 0 failed" in proc.stdout  # every damaged one ran again
    after = pd.read_csv(out / "results.csv")
    assert list(after["run_id"]) == list(before["run_id"]) and (after["status"] == "ok").all()
    for key in KEYS:  # the reruns give the first runs' numbers (same scenario, same code: 1e-9), row by
        # row: a damaged summary taken as a result would show here (another run's ambient, +100 N, nan)
        assert after[key].tolist() == pytest.approx(before[key].tolist(), rel=1e-9, abs=1e-9), key


# -- one sweep per folder ------------------------------------------------------------------------------

def test_a_second_different_sweep_into_the_folder_is_refused(finished, tmp_path):
    _, done, before = finished
    out = tmp_path / "sweep"
    shutil.copytree(done, out)
    other = write_sweep(tmp_path / "other", {"grid": {"ambient_degC": [25.0]}}, name="other")
    one_message(sweep_cli(other, out), 2, str(out), "another sweep")
    pd.testing.assert_frame_equal(pd.read_csv(out / "results.csv"), before)  # the first table is kept
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(before["run_id"].unique())


def test_a_sweep_into_a_run_folder_is_refused(tmp_path):
    base = write_base(tmp_path)
    run = ballscrew("run", str(base), "--backend", "inprocess", "--no-progress", "--out", str(tmp_path / "out"))
    assert run.returncode == 0, run.stderr
    files = sorted(p.name for p in (tmp_path / "out").iterdir())
    path = write_sweep(tmp_path, {"grid": {"ambient_degC": [25.0]}})
    one_message(sweep_cli(path, tmp_path / "out"), 2, "exchanges.csv", "which no sweep writes")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == files  # the run's folder is as it was


@pytest.mark.parametrize("entry", ["runs/<id>", "runs/<id>/summary.json", "results.csv", "sweep_summary.json"])
def test_a_damaged_sweep_folder_entry_is_named(finished, tmp_path, entry):
    path, done, _ = finished
    out = tmp_path / "sweep"
    shutil.copytree(done, out)
    rid = pd.read_csv(out / "plan.csv")["run_id"][0]
    target = out / entry.replace("<id>", rid)
    if target.is_dir():  # a folder where a file belongs, or the reverse
        shutil.rmtree(target)
        target.write_text("x")
    else:
        target.unlink()
        target.mkdir()
    name = entry.replace("<id>", rid)
    one_message(sweep_cli(path, out), 2, f"'{name}'", "a sweep writes")


def test_dry_run_and_sweep_out_a_file_are_refused(tmp_path):
    path = write_sweep(tmp_path, {"grid": {"ambient_degC": [25.0]}})
    target = tmp_path / "file"
    target.write_text("x")
    for extra in (["--dry-run"], []):
        one_message(sweep_cli(path, target, *extra), 2, "--out", str(target), "is a file")
        assert target.read_text() == "x"


# -- axes and plots --------------------------------------------------------------------------------

def test_an_integer_sample_axis_without_a_whole_number_is_refused(tmp_path):
    body = {"sample": {"method": "latin_hypercube", "size": 4, "axes": {
        "mechanics.load_steps": {"low": 2.2, "high": 2.8, "integer": True}}}}
    one_message(sweep_cli(write_sweep(tmp_path, body), tmp_path / "out", "--dry-run"), 2,
                "mechanics.load_steps", "2.2", "2.8", "whole number")


def test_an_integer_sample_axis_stays_in_its_range(tmp_path):
    body = {"sample": {"method": "latin_hypercube", "size": 8, "axes": {
        "mechanics.load_steps": {"low": 2.2, "high": 4.5, "integer": True}}}}
    proc = sweep_cli(write_sweep(tmp_path, body), tmp_path / "out", "--dry-run")
    assert proc.returncode == 0, proc.stderr
    values = set(pd.read_csv(tmp_path / "out" / "plan.csv")["mechanics.load_steps"])
    assert values <= {3.0, 4.0} and values  # the whole numbers in [2.2, 4.5]


def test_the_run_count_is_checked_before_the_combinations_are_made(tmp_path):
    grid = {key: {"start": 1, "stop": 2, "num": 10000} for key in
            ("ambient_degC", "operating_cycle.max_speed_rpm", "duration_s")}
    limit = 2 * 1024 ** 3   # 10000^3 combinations in memory needed 9 GB and ended in MemoryError

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    proc = subprocess.run([BALLSCREW, "sweep", str(write_sweep(tmp_path, {"grid": grid})), "--dry-run",
                           "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=HANG_BOUND_S,
                          preexec_fn=cap)
    one_message(proc, 2, "1000000000000 runs", "at most 100000")  # 10000^3 = 1e12
    assert not (tmp_path / "out").exists()


def test_a_plan_holds_one_rig_text(tmp_path):
    """Planning keeps no copy of the rig text per run (a 100000-run plan held 100000 copies, 3.8 GB)."""
    from ballscrew_cosim.sweep.config import load_sweep

    sweep = load_sweep(write_sweep(tmp_path, {"grid": {"ambient_degC": {"start": 15, "stop": 30, "num": 200}}}))
    assert len(sweep.runs) == 200
    assert len({id(run.rig_text) for run in sweep.runs}) == 1
    assert not any("scenario_text" in vars(run) for run in sweep.runs)  # made when a run is submitted


@pytest.mark.parametrize("plots, words", [
    ({"map_axes": ["ambient_degC", "duration_s"]}, ["plots.map_axes", "duration_s", "ambient_degC"]),
    ({"load_case_N": 1234}, ["plots.load_case_N", "1234", "0, 3000"]),
])
def test_plot_keys_that_match_nothing_are_refused(tmp_path, plots, words):
    body = {"grid": {"ambient_degC": [20.0, 25.0], "mechanics.load_steps": [2, 3]}, "plots": plots}
    one_message(sweep_cli(write_sweep(tmp_path, body), tmp_path / "out", "--dry-run"), 2, *words)


def test_stdout_names_no_plots_folder_that_was_not_written(tmp_path):
    proc = sweep_cli(write_sweep(tmp_path, {"grid": {"ambient_degC": [25.0]}}), tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert not (tmp_path / "out" / "plots").exists()  # one value per axis: nothing to plot against
    assert "plots in" not in proc.stdout and "no plots" in proc.stdout
