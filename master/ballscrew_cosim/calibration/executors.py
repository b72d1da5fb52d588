"""Evaluating a swarm: in this process (serial) or on Dask distributed, one task per particle and speed.

Both evaluators call the same pure task :func:`ballscrew_cosim.calibration.models.evaluate_case`
and return the same per-sensor MSPE array, so a Dask run gives bit-identical costs to a serial run.
Dask tasks are submitted with ``pure=True`` (key = hash of the inputs) and ``retries``; a task on
a worker that dies is rescheduled by the scheduler on another worker. The experiments and the
measured targets are scattered once to every worker (``broadcast=True``), so a task ships only
a parameter dict and returns a few floats.
"""
from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator, Sequence

import numpy as np

from ballscrew_rig import UserInputError

from .models import ExperimentCase, evaluate_case

SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""Worker environment: one core per worker, no hidden BLAS threads competing for it."""


class SerialEvaluator:
    """Evaluate every particle and experiment in this process, in a fixed order."""

    workers = 1

    def __init__(self, cases: Sequence[ExperimentCase], targets: Sequence[np.ndarray]) -> None:
        self.cases, self.targets = list(cases), list(targets)

    def __call__(self, params: Sequence[dict[str, float]]) -> np.ndarray:
        """Per-sensor MSPE, shape (particles, experiments, sensors)."""
        return np.array([[evaluate_case(c, p, t) for c, t in zip(self.cases, self.targets)] for p in params])


class DaskEvaluator:
    """Evaluate on a Dask cluster: one task per (particle, experiment).

    Parameters
    ----------
    client
        A connected ``distributed.Client``.
    cases, targets
        The experiments and their measured temperatures at the model instants [degC].
    retries
        Retries of a task that raised (worker death is handled by the scheduler anyway).
    """

    def __init__(self, client, cases: Sequence[ExperimentCase], targets: Sequence[np.ndarray], retries: int = 3) -> None:
        self.client, self.retries = client, retries
        self.cases = list(cases)
        self._cases = client.scatter(self.cases, broadcast=True, hash=True)
        self._targets = client.scatter([np.asarray(t) for t in targets], broadcast=True, hash=True)

    @property
    def workers(self) -> int:
        return len(self.client.scheduler_info(n_workers=-1).get("workers", {}))

    def __call__(self, params: Sequence[dict[str, float]]) -> np.ndarray:
        futures = [self.client.submit(evaluate_case, c, p, t, pure=True, retries=self.retries)
                   for p in params for c, t in zip(self._cases, self._targets)]
        results = self.client.gather(futures)
        n_cases = len(self.cases)
        return np.array([results[i * n_cases:(i + 1) * n_cases] for i in range(len(params))])


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[object]:
    """A client to ``scheduler``, or to a new LocalCluster (one single-threaded worker process per core).

    Raises
    ------
    UserInputError
        The scheduler address cannot be reached.
    """
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise UserInputError(f"--scheduler '{scheduler}': cannot connect ({exc}); allowed: the address of a "
                                 "running Dask scheduler, e.g. tcp://127.0.0.1:8786") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                      host="127.0.0.1", env=dict(SINGLE_THREAD_ENV), silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client
