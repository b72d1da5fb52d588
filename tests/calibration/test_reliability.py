"""``ballscrew calibrate`` as a careless or hostile user meets it: logs near and at 0 degC,
inconsistent checkpoints, a --scheduler address where no Dask scheduler listens, Ctrl-C and SIGTERM,
absurd logs.

The reference of every CLI assertion is the CLI's contract (cli.py docstring): exit 0 / 1 / 2 / 130,
one line on stderr and never a traceback; of a message, the rule of docs/architecture.md "one
message naming the key, the value and what is allowed". Calibrations run on the lumped stand-in
(:mod:`helpers.lumped_model`) with noise-free twin logs, so the truth is known.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import pytest
import yaml
from ballscrew_cosim.calibration.measured_data import read_log
from ballscrew_cosim.calibration.thermal import checkpoint as ckpt
from ballscrew_cosim.calibration.thermal.calibrate import build_problem, calibrate
from ballscrew_cosim.calibration.thermal.config import load_calibration
from ballscrew_cosim.calibration.thermal.indices import cost, mspe
from ballscrew_cosim.calibration.thermal.models import simulate_case
from ballscrew_rig import UserInputError
from helpers import ROOT
from helpers.calibration import TRUTH, write_small_calibration
from helpers.dask_processes import free_port, surviving_pids

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.dask]

BALLSCREW = str(Path(sys.executable).parent / "ballscrew")  # the installed console script
HANG_BOUND_S = 600  # not a timing assertion: only the bound after which a hang counts as a failure
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT / "tests"), os.environ.get("PYTHONPATH")])))
"""The CLI and its Dask workers import the lumped stand-in model from tests/."""
QUIET = lambda s: None  # noqa: E731


def ballscrew(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([BALLSCREW, *args], capture_output=True, text=True, env=ENV, timeout=HANG_BOUND_S)


def assert_one_message(proc: subprocess.CompletedProcess, code: int) -> str:
    """Exit ``code`` with exactly one non-empty line on stderr and no traceback; returns the line."""
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == code, proc.stderr[-3000:]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    return lines[0]


def _shift_logs(folder: Path, by_K: float) -> None:
    for log in (folder / "logs").glob("*.csv"):
        frame = pd.read_csv(log)
        for col in frame.columns[1:]:
            frame[col] = (frame[col] + by_K).round(3)
        frame.to_csv(log, index=False)


# -- Eq. 50 / 52 near and at 0 degC -----------------------------------------------------------------

def test_logs_at_0_degC_calibrate_with_exit_0_and_finite_indices(tmp_path):
    # Twin logs shifted by -20 K: ambient exactly 0 degC, and T6 reads 0.000 degC at the first compared
    # instant (30 s, rounded to 1 mK). Before the fix Eq. 50 divided by y^2 = 0: every particle cost
    # +inf and the CLI said "every particle ... failed to simulate" (exit 2, a wrong cause).
    path = write_small_calibration(tmp_path, iterations=3)
    _shift_logs(tmp_path, -20.0)
    cal = load_calibration(path)
    problem = build_problem(cal)
    assert min(abs(problem.targets[0][0, :])) == 0.0                         # the case of the issue is there
    # the truth made the logs (noise-free; the stand-in is linear in T - T_amb): its cost is the 1 mK
    # rounding's, (5e-4 K / 273 K)^2 ~ 3e-12 per sensor and speed; bound 1e-10
    truth = cal.full_parameters(np.array([TRUTH[n] for n in cal.names]))
    assert cost([mspe(t, simulate_case(c, truth)) for c, t in zip(problem.cases, problem.targets)]) < 1e-10
    proc = ballscrew("calibrate", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    assert math.isfinite(result["best_cost"]) and result["best_cost"] <= result["start_cost"]  # particle 0 = start
    table = pd.read_csv(tmp_path / "out" / "index_table.csv", header=[0, 1, 2], index_col=0)
    for kind in ("MSPE", "Error %", "Error K", "RMSE K"):
        values = table.xs(kind, axis=1, level=2).to_numpy(dtype=float)
        assert np.all(np.isfinite(values)), kind
    # Error % = Error K / (y(n) in K) * 100: with y(n) >= 273 K it is at most 0.37 % per K of error
    ratio = np.abs(table.xs("Error %", axis=1, level=2).to_numpy(float)) / \
        np.maximum(np.abs(table.xs("Error K", axis=1, level=2).to_numpy(float)), 1e-300)
    assert np.all(ratio <= 100.0 / 273.15 + 1e-9)


# -- inconsistent checkpoints -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A two-iteration serial calibration and its checkpoint document."""
    folder = tmp_path_factory.mktemp("ckpt")
    path = write_small_calibration(folder, iterations=2)
    calibrate(load_calibration(path), out_dir=folder / "out", report_outputs=False, log=QUIET)
    return path, json.loads((folder / "out" / ckpt.FILE_NAME).read_text())


def _truncate(a):
    return a[:-1]


MUTATIONS = {
    "iteration 1e30": ("state.iteration", lambda s: s.update(iteration=1e30)),
    "iteration -5": ("state.iteration", lambda s: s.update(iteration=-5)),
    "iteration true": ("state.iteration", lambda s: s.update(iteration=True)),
    "x truncated": ("state.x", lambda s: s.update(x=_truncate(s["x"]))),
    "x row of wrong length": ("state.x", lambda s: s["x"][3].append(0.5)),
    "x outside the unit cube": ("state.x", lambda s: s["x"][0].__setitem__(0, 7.0)),
    "v with NaN": ("state.v", lambda s: s["v"][1].__setitem__(2, float("nan"))),
    "pbest_f truncated": ("state.pbest_f", lambda s: s.update(pbest_f=_truncate(s["pbest_f"]))),
    "pbest_f below gbest": ("state.pbest_f", lambda s: s["pbest_f"].__setitem__(0, -1.0)),
    "history truncated": ("state.history", lambda s: s.update(history=_truncate(s["history"]))),
    "gbest_x of wrong length": ("state.gbest_x", lambda s: s.update(gbest_x=s["gbest_x"] + [0.1])),
    "gbest_f text": ("state.gbest_f", lambda s: s.update(gbest_f="small")),
    "stall negative": ("state.stall", lambda s: s["stall"].__setitem__(0, -1)),
    "refreshed 1e9": ("state.refreshed", lambda s: s.update(refreshed=10 ** 9)),
    "rng_state of another generator": ("state.rng_state", lambda s: s["rng_state"].update(bit_generator="MT19937")),
    "stall missing": ("state.stall", lambda s: s.pop("stall")),
}


@pytest.mark.parametrize("mutation", list(MUTATIONS))
def test_inconsistent_checkpoint_is_refused_naming_key_and_value(finished, tmp_path, mutation):
    path, doc = finished
    key, mutate = MUTATIONS[mutation]
    bad = json.loads(json.dumps(doc))
    mutate(bad["state"])
    problem = build_problem(load_calibration(path))
    o = problem.options
    file = tmp_path / ckpt.FILE_NAME
    file.write_text(json.dumps(bad))
    with pytest.raises(UserInputError) as err:
        ckpt.load(file, problem.fingerprint(), o.particles, len(problem.names), o.max_velocity)
    message = str(err.value)
    assert f"key '{key}'" in message and "allowed:" in message and "\n" not in message
    # the unmutated document is accepted (the refusal is the mutation's)
    file.write_text(json.dumps(doc))
    state = ckpt.load(file, problem.fingerprint(), o.particles, len(problem.names), o.max_velocity)
    assert state.iteration == 2 and len(state.history) == 2


def test_checkpoint_of_a_changed_calibration_names_the_fingerprint(finished, tmp_path):
    path, doc = finished
    problem = build_problem(load_calibration(path))
    file = tmp_path / ckpt.FILE_NAME
    file.write_text(json.dumps(dict(doc, fingerprint="0" * 64)))
    with pytest.raises(UserInputError, match="key 'fingerprint' has value \"0000.*different calibration"):
        ckpt.load(file, problem.fingerprint(), problem.options.particles, len(problem.names), 0.2)


@pytest.mark.parametrize("iteration", [1e30, -5])
def test_cli_checkpoint_with_absurd_iteration_exits_2_naming_it(finished, tmp_path, iteration):
    # before: 1e30 exited 0 with 0 evaluations; -5 ran 8 iterations and reported 3
    path, doc = finished
    bad = json.loads(json.dumps(doc))
    bad["state"]["iteration"] = iteration
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / ckpt.FILE_NAME).write_text(json.dumps(bad))
    line = assert_one_message(ballscrew("calibrate", str(path), "--out", str(tmp_path / "out")), 2)
    assert "state.iteration" in line and json.dumps(iteration) in line and "integer from 0 to" in line


# -- --scheduler where no Dask scheduler listens ----------------------------------------------------

def test_scheduler_address_of_an_http_server_exits_2_naming_it(small_calibration):
    # before: Client(address, timeout="10s") bounds only the TCP connect; the handshake then waited
    # more than 400 s for an HTTP server's reply, without a word
    port = free_port()
    server = subprocess.Popen([sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(200):                           # wait until it listens
            if any(c.laddr.port == port for c in psutil.Process(server.pid).net_connections()):
                break
            time.sleep(0.05)
        address = f"tcp://127.0.0.1:{port}"
        line = assert_one_message(ballscrew("calibrate", str(small_calibration), "--scheduler", address), 2)
        assert address in line and "Dask scheduler" in line and "allowed:" in line
    finally:
        server.terminate()
        server.wait()


# -- Ctrl-C and SIGTERM -----------------------------------------------------------------------------


@pytest.mark.timeout(400)
@pytest.mark.parametrize("signum, to_group", [(signal.SIGINT, True), (signal.SIGTERM, False), (signal.SIGTERM, True)],
                         ids=["ctrl-c (SIGINT to the group)", "SIGTERM to the process", "SIGTERM to the group"])
def test_signal_during_local_dask_calibration_exits_130_one_line_checkpoint_intact(tmp_path, signum, to_group):
    # A terminal's Ctrl-C reaches the whole foreground process group, the local cluster's workers
    # too: before, each worker printed its asyncio/KeyboardInterrupt traceback.
    path = write_small_calibration(tmp_path, iterations=500, executor="dask")
    out = tmp_path / "out"
    proc = subprocess.Popen([BALLSCREW, "calibrate", str(path), "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV, start_new_session=True)
    try:
        for line in proc.stdout:
            if line.startswith("iteration 2/"):
                break
        descendants = [c.pid for c in psutil.Process(proc.pid).children(recursive=True)]
        assert len(descendants) >= 2                                # the two workers (and helpers)
        if to_group:
            os.killpg(proc.pid, signum)
        else:
            proc.send_signal(signum)
        _, err = proc.communicate(timeout=HANG_BOUND_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    lines = [line for line in err.splitlines() if line.strip()]
    assert proc.returncode == 130 and len(lines) == 1 and lines[0].startswith("interrupted"), err[-3000:]
    assert "Traceback" not in err
    assert surviving_pids(descendants) == []
    # the checkpoint is the state after a completed iteration and resumes (fingerprint and shapes checked)
    problem = build_problem(load_calibration(path))
    o = problem.options
    state = ckpt.load(out / ckpt.FILE_NAME, problem.fingerprint(), o.particles, len(problem.names), o.max_velocity)
    assert state.iteration >= 2 and len(state.history) == state.iteration
    assert not list(out.glob("*.tmp"))                             # no half-written file left


# -- absurd logs ------------------------------------------------------------------------------------

def _log_lines() -> list[str]:
    return (ROOT / "scenarios" / "calibration_data" / "twin_500rpm.csv").read_text().splitlines()


def _with_time(lines: list[str], row: int, value: str) -> list[str]:
    out = list(lines)
    out[row] = value + out[row][out[row].index(","):]
    return out


def _with_cell(lines: list[str], row: int, col: int, value: str) -> list[str]:
    out = list(lines)
    cells = out[row].split(",")
    cells[col] = value
    out[row] = ",".join(cells)
    return out


ABSURD_LOGS = {
    # name: (edit of the shipped log's lines, words the one message must contain)
    "one timestamp 1e12 (last row)": (lambda ls: _with_time(ls, len(ls) - 1, "1e12"),
                                      ["'time_s'", "line 902", "1000000000000.0", "bounded sampling"]),
    # median step 1 us, span 4800 s: a uniform grid of 4.8e9 samples (a MemoryError before)
    "500 samples 1 us apart, then 12 s": (
        lambda ls: [ls[0]] + [_with_time(ls, i, f"{i - 1}e-6")[i] for i in range(1, 501)]
        + [_with_time(ls, i, str(12 * (i - 500)))[i] for i in range(501, len(ls))], ["'time_s'", "bounded sampling"]),
    "time 1e308 then -1e308": (lambda ls: _with_time(_with_time(ls, 5, "1e308"), 6, "-1e308"),
                               ["'time_s'", "line(s) 7", "strictly increasing"]),
    "time NaN": (lambda ls: _with_time(ls, 10, "nan"), ["'time_s'", "line(s) 11", "finite number"]),
    "time inf": (lambda ls: _with_time(ls, 10, "inf"), ["'time_s'", "line(s) 11", "finite number"]),
    "duplicate row": (lambda ls: ls[:20] + [ls[19]] + ls[20:], ["'time_s'", "line(s) 21", "strictly increasing"]),
    "T1 of -300 degC": (lambda ls: _with_cell(ls, 3, 1, "-300"), ["'T1'", "line(s) 4", "-200 to 850 degC"]),
    "T11 of 1e6 degC": (lambda ls: _with_cell(ls, 3, 11, "1e6"), ["'T11'", "line(s) 4", "-200 to 850 degC"]),
    "T6 text": (lambda ls: _with_cell(ls, 8, 6, "warm"), ["'T6'", "line(s) 9", "'warm'"]),
}


@pytest.mark.parametrize("name", list(ABSURD_LOGS))
def test_absurd_log_is_refused_naming_file_line_and_rule(tmp_path, name):
    edit, words = ABSURD_LOGS[name]
    log = tmp_path / "log.csv"
    log.write_text("\n".join(edit(_log_lines())) + "\n")
    with pytest.raises(UserInputError) as err:
        read_log(log, ["T1", "T6"])
    message = str(err.value)
    assert str(log) in message and "allowed:" in message and "\n" not in message
    for word in words:
        assert word in message, (word, message)


def test_cli_log_with_a_1e12_timestamp_exits_2_naming_file_and_line(tmp_path):
    # before: MemoryError in the low-pass filter (a uniform grid of 8e10 samples), a traceback
    doc = yaml.safe_load((ROOT / "scenarios" / "calibration_bearings.yaml").read_text())   # rig: a shipped name
    lines = _log_lines()
    (tmp_path / "bad.csv").write_text("\n".join(_with_time(lines, len(lines) - 1, "1e12")) + "\n")
    for e in doc["experiments"]:
        e["log"] = str(tmp_path / "bad.csv")
    (tmp_path / "cal.yaml").write_text(yaml.safe_dump(doc))
    line = assert_one_message(ballscrew("calibrate", str(tmp_path / "cal.yaml"), "--out", str(tmp_path / "o")), 2)
    assert str(tmp_path / "bad.csv") in line and "line 902" in line and "bounded sampling" in line


@pytest.mark.parametrize("cutoff_period_s", [8_614_179_590.0, 20000.0])
def test_lowpass_cutoff_beyond_the_log_span_is_refused_naming_the_key(cutoff_period_s):
    # found by the long fuzz run: 8.6e9 s gave numpy.linalg.LinAlgError (singular filter initial
    # conditions, Wn = 2 * 12 s / 8.6e9 s); the shipped 3 h log spans 10800 s
    from ballscrew_cosim.calibration.measured_data import lowpass

    frame = read_log(ROOT / "scenarios" / "calibration_data" / "twin_500rpm.csv", ["T1"])
    with pytest.raises(UserInputError, match=r"cutoff_period_s = .*at most its span \(10800 s\)"):
        lowpass(frame["time_s"].to_numpy(), frame["T1"].to_numpy(), cutoff_period_s)


def test_a_folder_given_as_log_or_load_test_says_it_is_a_folder(tmp_path):
    """A directory where a CSV belongs: 'is a directory', not 'does not exist'."""
    from ballscrew_cosim.calibration.mechanical.config import read_load_test

    folder = tmp_path / "log.csv"
    folder.mkdir()
    for read, what in ((lambda p: read_log(p, ["T1"]), "measured log"), (read_load_test, "load test")):
        with pytest.raises(UserInputError, match=rf"{what} file '.*log.csv' is a directory; allowed: a CSV file"):
            read(folder)
