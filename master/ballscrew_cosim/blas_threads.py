"""One BLAS thread per scenario run: the variables that set it, and the limit for runs from Python.

A run's linear algebra is many small factorisations (the thermal band, the mechanical bordered band
and dense fallbacks): BLAS threads only add synchronisation to them. Measured on the reference
scenario: 7.9 s single-threaded against 17.2 s with two threads (CLI, 2 cores), and through the
Python API 11.2-12.4 s against 13.4-15.7 s (``wzl_500rpm_nuh`` in process, 2 cores, one other job).
Sweeps and calibrations scale by processes instead. The CLI sets the variables before NumPy loads;
a Python session has loaded NumPy already, so :func:`one_blas_thread` limits the loaded BLAS with
threadpoolctl for the run. A user's own setting of any of the variables wins in both.

No NumPy here: the CLI imports this module before NumPy.
"""
from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""The environment variables of the BLAS thread count (OpenBLAS, OpenMP, MKL)."""


def user_chose_threads() -> bool:
    """Any of :data:`BLAS_THREAD_VARIABLES` is set."""
    return any(name in os.environ for name in BLAS_THREAD_VARIABLES)


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """The block with one BLAS thread (threadpoolctl), unless the user chose a thread count."""
    if user_chose_threads():
        yield
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
