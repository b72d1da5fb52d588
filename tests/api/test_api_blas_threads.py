"""A run started from Python uses one BLAS thread (threadpoolctl reads the loaded BLAS, the reference),
the session's own count before and after it, and a user's own thread setting is left alone."""
from __future__ import annotations

import ballscrew_cosim as bc
import ballscrew_cosim.run as run_module
import pytest
from ballscrew_cosim.blas_threads import BLAS_THREAD_VARIABLES
from helpers import ROOT
from threadpoolctl import threadpool_info, threadpool_limits


def _blas_threads() -> set[int]:
    return {pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"}


@pytest.fixture
def seen(monkeypatch):
    """The BLAS thread counts during the run (the run itself replaced: only its frame is tested)."""
    during = []
    monkeypatch.setattr(run_module, "_execute", lambda *args, **kwargs: during.append(_blas_threads()) or "ran")
    return during


pytestmark = pytest.mark.skipif(not _blas_threads(), reason="no BLAS that threadpoolctl can see")


def test_a_run_from_python_has_one_blas_thread_and_gives_the_sessions_back(monkeypatch, seen):
    for name in BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    with threadpool_limits(limits=2, user_api="blas"):          # a notebook's BLAS with two threads
        assert _blas_threads() == {2}
        assert bc.simulate(bc.load_scenario(ROOT / "scenarios" / "quick.yaml"), "inprocess") == "ran"
        assert seen == [{1}]
        assert _blas_threads() == {2}


def test_a_users_thread_setting_wins(monkeypatch, seen):
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    with threadpool_limits(limits=2, user_api="blas"):
        bc.simulate(bc.load_scenario(ROOT / "scenarios" / "quick.yaml"), "inprocess")
        assert seen == [{2}]
