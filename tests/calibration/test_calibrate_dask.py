"""Dask distributed gives the serial result; a worker killed mid-run changes nothing.

Both tests use the lumped stand-in model and at most two single-threaded workers.
"""
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ballscrew_cosim.calibration.calibrate import calibrate
from ballscrew_cosim.calibration.config import load_calibration

from helpers import ROOT
from helpers.calibration import write_small_calibration

DASK = str(Path(sys.executable).with_name("dask"))
QUIET = lambda s: None  # noqa: E731


def _serial(cal, tmp_path):
    return calibrate(cal, out_dir=tmp_path / "serial", executor="serial", report_outputs=False, log=QUIET)


def test_local_cluster_matches_serial_bit_for_bit(tmp_path):
    cal = load_calibration(write_small_calibration(tmp_path, iterations=4))
    serial = _serial(cal, tmp_path)
    dist = calibrate(cal, out_dir=tmp_path / "dask", executor="dask", workers=2, report_outputs=False, log=QUIET)
    assert dist["workers"] == 2
    assert dist["cost_history"] == serial["cost_history"]
    assert dist["best_parameters"] == serial["best_parameters"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_workers(address: str, n: int, timeout: float = 60.0) -> None:
    from distributed import Client

    with Client(address, timeout="20s") as client:
        client.wait_for_workers(n, timeout=timeout)


@pytest.mark.timeout(240)
def test_real_scheduler_two_workers_one_killed_same_result(tmp_path):
    # finer increment: tasks of ~20 ms, so the kill lands while an iteration's tasks are in flight
    cal = load_calibration(write_small_calibration(tmp_path, iterations=6, time_increment_s=2.0))
    serial = _serial(cal, tmp_path)
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    # the workers import the calibration's model by its path, as on any cluster: tests/ is their PYTHONPATH
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT / "tests"), os.environ.get("PYTHONPATH")])))
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [DASK, "worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--nworkers", "1",
                 "--no-nanny", "--no-dashboard", "--death-timeout", "60"],
                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        _wait_for_workers(address, 2)
        victim = procs[2]
        killed = threading.Event()

        def kill_soon(state):
            if state.iteration == 2 and not killed.is_set():
                def kill():
                    time.sleep(0.05)          # iteration 3's tasks are running now
                    victim.send_signal(signal.SIGKILL)
                    killed.set()
                threading.Thread(target=kill, daemon=True).start()

        dist = calibrate(cal, scheduler=address, out_dir=tmp_path / "dist", report_outputs=False,
                         on_iteration=kill_soon, log=QUIET)
        assert killed.is_set() and victim.wait(10) == -signal.SIGKILL
        assert dist["workers"] == 2          # counted at the start
        from distributed import Client
        with Client(address, timeout="20s") as client:
            assert len(client.scheduler_info(n_workers=-1)["workers"]) == 1
        assert dist["cost_history"] == serial["cost_history"]
        assert dist["best_parameters"] == serial["best_parameters"]
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                p.kill()
