"""A sweep on Dask gives the serial table; a worker killed in the middle changes no result.

At most two single-threaded workers; runs of one simulated minute.
"""
from __future__ import annotations

import os
import signal
import threading

import pandas as pd
import pytest
from ballscrew_cosim.cli import main
from ballscrew_cosim.sweep.config import load_sweep
from ballscrew_cosim.sweep.run import run_sweep
from helpers.dask_processes import scheduler_and_workers
from helpers.sweep import RESULT_COLUMNS, write_sweep

pytestmark = [pytest.mark.slow, pytest.mark.dask]

BODY = {"grid": {"operating_cycle.max_speed_rpm": [500, 1000, 2000], "ambient_degC": [20, 25]}}
COLS = ["combination", "run_id", "status", "operating_cycle.max_speed_rpm", "ambient_degC"] + RESULT_COLUMNS


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    folder = tmp_path_factory.mktemp("serial")
    sweep = load_sweep(write_sweep(folder, BODY))
    run_sweep(sweep, folder / "out", executor="serial", progress=False)
    return pd.read_csv(folder / "out" / "results.csv")[COLS]


@pytest.mark.timeout(300)
def test_local_cluster_from_the_command_line_matches_serial(serial, tmp_path, capsys):
    path = write_sweep(tmp_path, BODY)
    code = main(["sweep", str(path), "--workers", "2", "--out", str(tmp_path / "out"), "--no-progress"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "6 runs: 6 ran, 0 reused, 0 failed (2 worker(s)" in out
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "out" / "results.csv")[COLS], serial)
    # again: everything is reused, nothing runs
    code = main(["sweep", str(path), "--workers", "1", "--out", str(tmp_path / "out"), "--no-progress"])
    assert code == 0 and "6 runs: 0 ran, 6 reused" in capsys.readouterr().out


@pytest.mark.timeout(300)
def test_real_scheduler_two_workers_one_killed_same_table(serial, tmp_path):
    from distributed import Client

    with scheduler_and_workers(2) as (address, procs):
        with Client(address, timeout="20s") as client:
            client.wait_for_workers(2, timeout=60)
            victim = procs[2]
            victim_address = next(addr for addr, pid in client.run(os.getpid).items() if pid == victim.pid)
            killed = threading.Event()
            in_flight: list[int] = []

            def kill_after_first_result(record):
                if killed.is_set():
                    return
                # the victim is running (or holds) runs right now: kill it without warning
                in_flight.append(len(client.processing(workers=[victim_address]).get(victim_address, ())))
                victim.send_signal(signal.SIGKILL)
                killed.set()

            sweep = load_sweep(write_sweep(tmp_path, BODY))
            res = run_sweep(sweep, tmp_path / "out", client=client, progress=False, on_result=kill_after_first_result)
            assert killed.is_set() and victim.wait(10) == -signal.SIGKILL
            assert in_flight and in_flight[0] >= 1          # the kill took runs with it
            assert res["ok"] == 6 and res["failed"] == 0
            assert len(client.scheduler_info(n_workers=-1)["workers"]) == 1
        pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "out" / "results.csv")[COLS], serial)
