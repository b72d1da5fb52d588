"""A real Dask scheduler and workers as separate processes on loopback, for the tests that kill a
worker in the middle of a calibration or a sweep (as a user's cluster would lose one)."""
from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
from pathlib import Path
from typing import Iterator

DASK = str(Path(sys.executable).with_name("dask"))


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def scheduler_and_workers(workers: int, pythonpath: list[str] = ()) -> Iterator[tuple[str, list[subprocess.Popen]]]:
    """Start ``dask scheduler`` and ``workers`` single-threaded ``dask worker`` processes (no nanny,
    so a killed worker stays dead); yield (scheduler address, [scheduler, worker 1, ...]); stop all.

    ``pythonpath``: folders the workers import from (e.g. tests/ for a test-only model).
    """
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [*map(str, pythonpath), os.environ.get("PYTHONPATH")]))
    quiet = {"env": env, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              **quiet)]
    try:
        for _ in range(workers):
            procs.append(subprocess.Popen(
                [DASK, "worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--nworkers", "1",
                 "--no-nanny", "--no-dashboard", "--death-timeout", "60"], **quiet))
        yield address, procs
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                p.kill()


def surviving_pids(pids, bound_s: float = 60.0) -> list[int]:
    """PIDs of ``pids`` still running (not zombies) after waiting up to ``bound_s`` (a hang bound)."""
    import time

    import psutil

    end = time.monotonic() + bound_s
    while True:
        alive = []
        for pid in pids:
            try:
                if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                    alive.append(pid)
            except psutil.NoSuchProcess:
                pass
        if not alive or time.monotonic() > end:
            return alive
        time.sleep(0.2)
