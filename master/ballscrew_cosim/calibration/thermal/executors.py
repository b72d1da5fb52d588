"""Evaluating a swarm: in this process (serial) or on Dask distributed, one task per particle and speed.

Both evaluators call the same pure task :func:`ballscrew_cosim.calibration.thermal.models.evaluate_case`
and return the same per-sensor MSPE array, so a Dask run gives bit-identical costs to a serial run.
Dask tasks are submitted with ``pure=True`` (key = hash of the inputs) and ``retries``; a task on
a worker that dies is rescheduled by the scheduler on another worker. The experiments and the
measured targets are scattered once to every worker (``broadcast=True``), so a task ships only
a parameter dict and returns a few floats.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .models import ExperimentCase, evaluate_case

POLL_S = 0.25
"""How often a Dask evaluation looks for a pending signal while its tasks run [s]."""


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
    stop
        Polled every :data:`POLL_S` while the tasks run: a signal name (e.g. ``'SIGINT'``) makes the
        call raise KeyboardInterrupt in this frame (see :func:`ballscrew_cosim.interrupts.deferred`).
    """

    def __init__(self, client, cases: Sequence[ExperimentCase], targets: Sequence[np.ndarray], retries: int = 3,
                 stop: Callable[[], str | None] | None = None) -> None:
        self.client, self.retries, self.stop = client, retries, stop
        self.cases = list(cases)
        self._target_arrays = [np.asarray(t) for t in targets]
        self._scatter()
        increments = [c.duration_s / c.time_increment_s for c in self.cases]
        self._longest_first = sorted(range(len(self.cases)), key=lambda j: -increments[j])

    def _scatter(self) -> None:
        """The experiments and targets on every worker, once (not pickled into every task)."""
        self._cases = self.client.scatter(self.cases, broadcast=True, hash=True)
        self._targets = self.client.scatter(self._target_arrays, broadcast=True, hash=True)

    @property
    def workers(self) -> int:
        return len(self.client.scheduler_info(n_workers=-1).get("workers", {}))

    def __call__(self, params: Sequence[dict[str, float]]) -> np.ndarray:
        """The costs of every particle (rows) and experiment (columns); an iteration whose tasks the
        scheduler cancelled (a killed worker took data the tasks needed: "already forgotten") is
        scattered and run again, up to ``LOST_ITERATION_RETRIES`` times: the tasks are pure, so the
        result is the same."""
        import concurrent.futures

        for attempt in range(LOST_ITERATION_RETRIES + 1):
            try:
                return self._iteration(params)
            except concurrent.futures.CancelledError:
                if attempt == LOST_ITERATION_RETRIES:
                    raise
                self._scatter()
        raise AssertionError("unreachable")

    def _iteration(self, params: Sequence[dict[str, float]]) -> np.ndarray:
        from distributed import wait

        # longest experiments first (most increments; the tasks of an experiment cost about the same):
        # the iteration then ends on short tasks and the workers idle less while the last ones run
        n_cases = len(self.cases)
        futures = [None] * (len(params) * n_cases)
        for j in self._longest_first:
            for i, p in enumerate(params):
                futures[i * n_cases + j] = self.client.submit(evaluate_case, self._cases[j], p, self._targets[j],
                                                              pure=True, retries=self.retries)
        while True:
            signal_name = self.stop() if self.stop is not None else None
            if signal_name:
                self.client.cancel(futures)
                raise KeyboardInterrupt(signal_name)
            try:
                wait(futures, timeout=POLL_S)
                break
            except TimeoutError:
                continue
        results = self.client.gather(futures)
        return np.array([results[i * n_cases:(i + 1) * n_cases] for i in range(len(params))])


LOST_ITERATION_RETRIES = 2
"""Runs of an iteration again after the scheduler cancelled its tasks (see DaskEvaluator.__call__)."""
