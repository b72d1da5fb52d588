"""``ballscrew calibrate`` and ``ballscrew sweep`` as a careless user meets them (second round): a log
of constant sensors, Ctrl-C while the local Dask cluster starts its workers.

References: the CLI's contract (cli.py docstring: exit 2 with one line naming the key, the value and
what is allowed; Ctrl-C exit 130, nothing partial, no process left behind) and thesis Eq. 53 (R^2
divides by the variance of the measurement, so it is undefined for a constant one).
"""
from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest
from helpers import ROOT
from helpers.calibration import write_small_calibration
from helpers.dask_processes import surviving_pids

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.dask]

BALLSCREW = str(Path(sys.executable).parent / "ballscrew")  # the installed console script
HANG_BOUND_S = 600  # not a timing assertion: only the bound after which a hang counts as a failure
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT / "tests"), os.environ.get("PYTHONPATH")])))
"""The CLI and its Dask workers import the lumped stand-in model from tests/."""


def ballscrew(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([BALLSCREW, *args], capture_output=True, text=True, env=ENV, timeout=HANG_BOUND_S)


def _constant_logs(folder: Path, value_degC: float) -> None:
    for log in (folder / "logs").glob("*.csv"):
        frame = pd.read_csv(log)
        for col in frame.columns[1:]:
            frame[col] = value_degC
        frame.to_csv(log, index=False)


@pytest.mark.parametrize("value_degC", [0.0, 21.5])
def test_log_of_constant_sensors_is_refused_naming_them(tmp_path, value_degC):
    # before: the calibration ran, and index_table.csv and the printed table said R^2 = -inf
    path = write_small_calibration(tmp_path, iterations=2)
    _constant_logs(tmp_path, value_degC)
    out = tmp_path / "out"
    proc = ballscrew("calibrate", str(path), "--out", str(out))
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    line = lines[0]
    assert "T1, T6, T9, T17" in line and "constant" in line and f"{value_degC:g} degC" in line
    assert "R^2" in line and "allowed:" in line and "twin_500rpm.csv" in line
    assert not (out / "index_table.csv").exists() and not (out / "result.json").exists()


def test_one_constant_sensor_is_named_alone(tmp_path):
    path = write_small_calibration(tmp_path, iterations=2)
    log = tmp_path / "logs" / "twin_1000rpm.csv"
    frame = pd.read_csv(log)
    frame["T9"] = 20.0
    frame.to_csv(log, index=False)
    proc = ballscrew("calibrate", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert "experiment '1000rpm'" in proc.stderr and "sensor(s) T9 read" in proc.stderr


def test_varying_logs_still_give_finite_r_squared(tmp_path):
    # the refusal is the constant log's: the same calibration with its twin logs runs and every R^2
    # of index_table.csv is a finite number (Eq. 53 with a varying measurement)
    path = write_small_calibration(tmp_path, iterations=2)
    proc = ballscrew("calibrate", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    table = pd.read_csv(tmp_path / "out" / "index_table.csv", header=[0, 1, 2], index_col=0)
    r2 = table.xs("R^2", axis=1, level=2).to_numpy(dtype=float)
    assert r2.size and all(math.isfinite(v) for v in r2.ravel())


# -- Ctrl-C while the local cluster starts its workers ------------------------------------------------

START_DELAYS_S = (0.0, 0.4, 1.0, 2.0)
"""When the Ctrl-C comes, after the command's first child process appeared (the local cluster's
start takes 1-5 s on this machine: the delays fall inside it or at its end, the last one possibly
after a small calibration's first iterations)."""


def _children(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _ctrl_c_during_start(args: list[str], delay_s: float) -> tuple[subprocess.Popen, str, str, set[int]]:
    """Start ``ballscrew args`` in its own process group, wait for its first child, wait ``delay_s``
    more, send SIGINT to the group (a terminal's Ctrl-C); return the process, its output and every
    child PID seen."""
    proc = subprocess.Popen([BALLSCREW, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                            start_new_session=True)
    seen: set[int] = set()
    try:
        end = time.monotonic() + HANG_BOUND_S
        while not seen and proc.poll() is None and time.monotonic() < end:
            seen |= {c.pid for c in _children(proc.pid)}
            time.sleep(0.01)
        assert seen, "the command started no process (no local cluster?)"
        stop = time.monotonic() + delay_s
        while time.monotonic() < stop:
            seen |= {c.pid for c in _children(proc.pid)}
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGINT)
        while proc.poll() is None and time.monotonic() < end:   # children that start after the signal
            seen |= {c.pid for c in _children(proc.pid)}
            time.sleep(0.05)
        out, err = proc.communicate(timeout=HANG_BOUND_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc, out, err, seen


def _assert_interrupted(proc: subprocess.Popen, err: str, seen: set[int]) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert proc.returncode == 130, err[-3000:]
    assert len(lines) == 1 and lines[0] == "interrupted (SIGINT)" and "Traceback" not in err, err[-3000:]
    assert surviving_pids(seen) == []


@pytest.mark.timeout(600)
@pytest.mark.parametrize("delay_s", START_DELAYS_S)
def test_ctrl_c_while_the_cluster_of_a_calibration_starts_exits_130_leaving_nothing(tmp_path, delay_s):
    # before: a Ctrl-C in these seconds was ignored (SIG_IGN while the workers were spawned) and the
    # calibration went on iterating
    path = write_small_calibration(tmp_path, iterations=500, executor="dask")
    out = tmp_path / "out"
    proc, stdout, err, seen = _ctrl_c_during_start(["calibrate", str(path), "--out", str(out)], delay_s)
    _assert_interrupted(proc, err, seen)
    assert "iteration 500/500" not in stdout     # stopped by the signal, not run to its end
    if re.search(r"^iteration \d+/500", stdout, flags=re.MULTILINE):
        # the cluster was up and iterations done before the signal (the later delays: a small
        # calibration's iteration takes well under a second): the checkpoint of the last one stays
        # for --resume (calibrate's docstring), no result file
        assert (out / "checkpoint.json").exists() and not (out / "index_table.csv").exists()
    else:
        assert not out.exists()                   # created by this run, nothing in it: removed


@pytest.mark.timeout(600)
@pytest.mark.parametrize("delay_s", START_DELAYS_S)
def test_ctrl_c_while_the_cluster_of_a_sweep_starts_exits_130_leaving_no_table(tmp_path, delay_s):
    # before: the sweep ran every run and exited 0
    from helpers.sweep import write_sweep

    path = write_sweep(tmp_path, {"grid": {"ambient_degC": [15, 20, 25, 30], "operating_cycle.max_speed_rpm": [500, 1000]}})
    out = tmp_path / "out"
    proc, _, err, seen = _ctrl_c_during_start(["sweep", str(path), "--out", str(out), "--workers", "2",
                                               "--no-progress"], delay_s)
    _assert_interrupted(proc, err, seen)
    assert not (out / "results.csv").exists() and not (out / "sweep_summary.json").exists()
