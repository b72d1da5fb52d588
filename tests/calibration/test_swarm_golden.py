"""The swarm of a reduced thesis nut calibration on the real thermal model is the recorded one.

Reference: ``tests/calibration/data/swarm_nuts_small.json``, recorded with the serial evaluator on
the code before the per-process caches of the model build and the cycle's heat schedule and before
the swarm's data were scattered once (commit d81af93). Everything that makes a task faster must
leave every particle's per-sensor MSPE (Eq. 50), hence the whole swarm, unchanged: tolerance 1e-12
relative (the recording was bit for bit; 1e-12 leaves room for nothing but the last bits of a
library that reorders a sum). The Dask path runs the same record on a LocalCluster of two workers.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from helpers.swarm_golden import GOLDEN, record

pytestmark = [pytest.mark.slow, pytest.mark.dask]

REL = 1e-12


def _assert_same(got: dict, want: dict) -> None:
    mspe, ref = np.array(got["mspe"]), np.array(want["mspe"])
    assert mspe.shape == ref.shape
    assert np.array_equal(np.isinf(mspe), np.isinf(ref))
    finite = np.isfinite(ref)
    np.testing.assert_allclose(mspe[finite], ref[finite], rtol=REL, atol=0)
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
