"""The local Dask cluster's settings that a user would otherwise meet (ballscrew_cosim.calibration.dask_cluster).

- It leaves the dashboard's port 8787 to others: with it taken (another cluster, a Jupyter
  dashboard, a second run), distributed's scheduler warned on stderr in four lines that it moved
  its HTTP server, which made a second concurrent calibration's output more than its one line.
- Its workers get one BLAS thread and not the nanny's MALLOC_TRIM_THRESHOLD_=65536, which cost a
  calibration task 198.5 instead of 164 ms CPU per particle (benchmarks/calibration.py --dask-cpu 3;
  the variable fixes glibc's mmap threshold, so large arrays were page-faulted afresh every run).
"""
from __future__ import annotations

import os
import socket

import pytest
from ballscrew_cosim.calibration.dask_cluster import dask_client

pytestmark = [pytest.mark.dask]


def test_a_local_cluster_starts_without_a_port_warning_when_8787_is_taken(recwarn):
    with socket.socket() as taken:
        try:
            taken.bind(("127.0.0.1", 8787))
            taken.listen()
        except OSError:
            pass                                 # in use already: the same situation
        with dask_client(None, 1) as client:
            assert client.submit(sum, [1, 2]).result() == 3
            port = client.cluster.scheduler.http_server.port
    assert port != 8787
    assert not [w for w in recwarn if "already in use" in str(w.message)]


def _environment(names):
    return {name: os.environ.get(name) for name in names}


def test_workers_have_one_blas_thread_and_glibcs_own_malloc_trimming(monkeypatch):
    from ballscrew_cosim.blas_threads import BLAS_THREAD_VARIABLES

    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)        # the user's own would be kept
    names = ("MALLOC_TRIM_THRESHOLD_", *BLAS_THREAD_VARIABLES)
    with dask_client(None, 2) as client:
        seen = client.run(_environment, names)
    assert len(seen) == 2
    for env in seen.values():
        assert env == {"MALLOC_TRIM_THRESHOLD_": None, **dict.fromkeys(BLAS_THREAD_VARIABLES, "1")}
