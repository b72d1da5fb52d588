"""``ballscrew calibrate`` and ``ballscrew sweep`` as a careless user meets them (second round): a log
of constant sensors, Ctrl-C while the local Dask cluster starts its workers.

References: the CLI's contract (cli.py docstring: exit 2 with one line naming the key, the value and
what is allowed; Ctrl-C exit 130, nothing partial, no process left behind) and thesis Eq. 53 (R^2
divides by the variance of the measurement, so it is undefined for a constant one).
"""
from __future__ import annotations

import math
import os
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
