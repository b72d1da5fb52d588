"""A local cluster leaves the dashboard's port 8787 to others: with it taken (another cluster, a
Jupyter dashboard, a second run), distributed's scheduler warned on stderr in four lines that it
moved its HTTP server, which made a second concurrent calibration's output more than its one line."""
from __future__ import annotations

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
