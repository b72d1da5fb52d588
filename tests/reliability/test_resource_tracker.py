"""A multiprocessing resource tracker killed under a Dask sweep (CLI subprocess): the sweep ends as
usual and says so in one line; no traceback reaches the terminal.

Reference: the CLI contract (never a traceback) and CPython 3.11's resource tracker, whose relaunched
process printed a ``KeyError`` traceback per semaphore the killed one had registered.
"""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil

from helpers.sweep import write_sweep

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

BALLSCREW = str(Path(sys.executable).parent / "ballscrew")
HANG_BOUND_S = 900  # not a timing assertion: only the bound after which a hang counts as a failure


def _tracker(proc: subprocess.Popen) -> psutil.Process | None:
    for child in psutil.Process(proc.pid).children():
        try:
            if any("resource_tracker" in part for part in child.cmdline()):
                return child
        except psutil.NoSuchProcess:
            continue
    return None


def test_a_killed_resource_tracker_prints_no_traceback(tmp_path):
    path = write_sweep(tmp_path, {"grid": {"ambient_degC": [20.0, 21.0, 22.0, 23.0]}})
    proc = subprocess.Popen([BALLSCREW, "sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1",
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    tracker, deadline = None, time.monotonic() + HANG_BOUND_S
    while tracker is None and proc.poll() is None and time.monotonic() < deadline:
        tracker = _tracker(proc)
        time.sleep(0.1)
    assert tracker is not None, "the local cluster started no resource tracker"
    tracker.send_signal(signal.SIGKILL)  # before the workers start: they register semaphores after it
    out, err = proc.communicate(timeout=HANG_BOUND_S)
    assert proc.returncode == 0, err
    assert "4 runs: 4 ran" in out
    assert "Traceback" not in err and "KeyError" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) <= 1 and all("resource tracker was killed" in line for line in lines), lines
