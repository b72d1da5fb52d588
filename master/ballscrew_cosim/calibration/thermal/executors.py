"""Evaluating a swarm: in this process (serial) or on Dask distributed, one task per particle (all speeds).

Both evaluators call the same pure task :func:`ballscrew_cosim.calibration.thermal.models.evaluate_particle`
(:func:`~ballscrew_cosim.calibration.thermal.models.evaluate_case` per speed) and return the same
per-sensor MSPE array, so a Dask run gives bit-identical costs to a serial run. One task per particle
rather than per particle and speed halves what the client and the scheduler spend per iteration
(about 8 ms of CPU per task on the cores the workers use); the tasks of a swarm cost about the same,
so the workers still share an iteration evenly.
Dask tasks are submitted with ``pure=True`` (key = hash of the inputs) and ``retries``; a task on
a worker that dies is rescheduled by the scheduler on another worker. The experiments and the
measured targets are scattered once to every worker (``broadcast=True``), so a task ships only
a parameter dict and returns a few floats.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .models import ExperimentCase, evaluate_particle

POLL_S = 0.25
"""How often a Dask evaluation looks for a pending signal while its tasks run [s]."""


class SerialEvaluator:
    """Evaluate every particle and experiment in this process, in a fixed order."""

    workers = 1

    def __init__(self, cases: Sequence[ExperimentCase], targets: Sequence[np.ndarray]) -> None:
        self.cases, self.targets = list(cases), list(targets)

    def __call__(self, params: Sequence[dict[str, float]]) -> np.ndarray:
        """Per-sensor MSPE, shape (particles, experiments, sensors)."""
        return np.array([evaluate_particle(self.cases, p, self.targets) for p in params])


class DaskEvaluator:
    """Evaluate on a Dask cluster: one task per particle.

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

        # one graph of the whole swarm (client.map), not one submission per particle: one message
        # to the scheduler instead of one per task, 8 ms instead of 40-95 ms per iteration in this
        # process (2 workers, 20 particles), while the workers wait for the iteration's first tasks
        n = len(params)
        futures = self.client.map(evaluate_particle, [self._cases] * n, list(params), [self._targets] * n,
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
        return np.array(self.client.gather(futures))


LOST_ITERATION_RETRIES = 2
"""Runs of an iteration again after the scheduler cancelled its tasks (see DaskEvaluator.__call__)."""
