"""The swarm of a reduced thesis nut calibration on the real thermal model is the recorded one.

Reference: ``tests/calibration/data/swarm_nuts_small.json``, recorded with the serial evaluator on
the code before the per-process caches of the model build and the cycle's heat schedule and before
the swarm's data were scattered once (commit d81af93). Everything that makes a task faster must
leave the swarm unchanged: the positions and the global best to 1e-12 relative (they are bit for
bit the recorded ones), the cost history to 1e-12 relative, every particle's per-sensor MSPE
(Eq. 50) to :data:`REL_MSPE`. The Dask path runs the same record on a LocalCluster of two workers.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from helpers.swarm_golden import GOLDEN, record

pytestmark = [pytest.mark.slow, pytest.mark.dask]

REL = 1e-12
REL_MSPE = 3e-11
"""The record's solves were OpenBLAS 0.3.30's dpbtrs (Haswell kernels: ddot sums in blocks of 16 with
fused multiply-adds); the time loop now substitutes over the factor's envelope in the order of the
netlib reference DTBSV, bit for bit what dpbtrs gives on the reference BLAS (test_thermal_kernel.py).
The two differ by about 6e-16 relative per solve, at most 1.8e-12 K after 3 h (measured on the
thesis-size cases), and the swarm's positions and best stay bit for bit the recorded ones; an MSPE of
3e-8..1.7e-7 K^2 (a sensor within 0.2-0.4 mK of the twin's log) moves by up to 1.54e-11 relative
(measured: 107 of the 432 above 1e-12, 5 above 1e-11). The old code's dpbtrs on the reference BLAS
solves to exactly the new bits (measured per solve), and on any other BLAS or CPU kernel (OpenBLAS'
AVX-512 ddot, MKL: other summation orders, not measured here) to differences of the same kind;
3e-11 is the measured bound with a factor 2."""


def _assert_same(got: dict, want: dict) -> None:
    mspe, ref = np.array(got["mspe"]), np.array(want["mspe"])
    assert mspe.shape == ref.shape
    assert np.array_equal(np.isinf(mspe), np.isinf(ref))
    finite = np.isfinite(ref)
    np.testing.assert_allclose(mspe[finite], ref[finite], rtol=REL_MSPE, atol=0)
    np.testing.assert_allclose(got["history"], want["history"], rtol=REL, atol=0)
    np.testing.assert_allclose(got["x"], want["x"], rtol=REL, atol=1e-15)
    np.testing.assert_allclose(got["gbest_x"], want["gbest_x"], rtol=REL, atol=1e-15)


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text())


def test_serial_swarm_is_the_recorded_one(golden):
    from ballscrew_cosim.calibration.thermal.executors import SerialEvaluator

    _assert_same(record(lambda p: SerialEvaluator(p.cases, p.targets)), golden)


@pytest.mark.timeout(300)
def test_dask_swarm_is_the_recorded_one(golden):
    from ballscrew_cosim.calibration.dask_cluster import dask_client
    from ballscrew_cosim.calibration.thermal.executors import DaskEvaluator

    with dask_client(None, 2) as client:
        _assert_same(record(lambda p: DaskEvaluator(client, p.cases, p.targets)), golden)
