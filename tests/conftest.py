"""Shared fixtures: paths of the project and the default rig."""
from __future__ import annotations

import os
import signal
from pathlib import Path

# One BLAS / OpenMP thread per process of the test session (this process, its xdist workers and every
# child they start inherit it; set before any test imports numpy). With N workers on N cores, each
# process running OpenBLAS with one thread per core oversubscribes the cores, and OpenBLAS's idle
# threads spin: measured on this 2-core machine beside two busy processes, the libcosim run of
# tests/fmu/test_ssp_nuh.py took 42.5 s with the default 2 threads and 19.7 s with 1 (11 s alone).
# The models' matrices are small band systems; their numbers do not depend on the thread count
# (the Dask workers of tests/helpers/dask_processes.py already run with 1 thread and their results
# equal the serial ones bit for bit, tests/calibration/test_calibrate_dask.py). A variable the user
# set is kept.
from ballscrew_cosim.blas_threads import BLAS_THREAD_VARIABLES  # noqa: E402 - no NumPy in it

for _variable in BLAS_THREAD_VARIABLES:
    os.environ.setdefault(_variable, "1")

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _signal_handlers_restored():
    """A test that runs the CLI in this process leaves its SIGINT / SIGTERM handlers installed
    (``interrupts.install``, as ``ballscrew`` does for its whole life): put back those from before
    the test, so that a later test (tests/api/test_api_interrupt.py) sees the interpreter's own
    whatever the order the tests run in."""
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, handler in before.items():
        signal.signal(s, handler)


@pytest.fixture(scope="session")
def project_root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def rig_path() -> Path:
    from ballscrew_rig import default_rig_path

    return default_rig_path()


@pytest.fixture(scope="session")
def rig(rig_path):
    from ballscrew_rig import load_rig

    return load_rig(rig_path)


@pytest.fixture(scope="session")
def built_fmus() -> dict[str, Path]:
    """The two FMUs, built once per test session into the project's fmus/ (rebuilt only when stale)."""
    from ballscrew_cosim.fmi.build import build_fmus

    return build_fmus(ROOT / "fmus")


@pytest.fixture(scope="session")
def quick_scenario():
    from ballscrew_cosim.scenario import load_scenario

    return load_scenario(ROOT / "scenarios" / "quick.yaml")


def pytest_addoption(parser):
    parser.addoption("--fuzz-long", action="store_true", default=False,
                     help="run the fuzzer (tests/fuzz) with a deep example budget instead of the small fixed-seed CI one")


def pytest_configure(config):
    from helpers.fuzz import register_profiles

    register_profiles(long=config.getoption("--fuzz-long"))


def pytest_collection_modifyitems(session, config, items):
    """On a pytest-xdist worker: the modules longest first (tests/helpers/module_seconds.py), the
    order in which ``--dist loadscope --no-loadscope-reorder`` (the README's test command) hands them
    out, so that the workers finish together. ``pytest`` alone keeps the order of the files."""
    if hasattr(config, "workerinput"):
        from helpers.module_seconds import longest_first

        items[:] = longest_first(items, ROOT)
