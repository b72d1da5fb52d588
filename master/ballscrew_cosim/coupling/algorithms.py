"""The coupling algorithms (NUH, UH: thesis §6.4.2, §6.4.3; iterative, adaptive): how the exchange
intervals are chosen and repeated. Each drives a :class:`~.session.Session` from t = 0 to the end
through ``advance`` (one exchange interval) and ``snapshot`` / ``restore`` (rollback), and returns
what it wants reported.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .protocol import COUPLING_COMPONENTS, SolverFailure
from .session import Exchange, Session


class CouplingAlgorithm(Protocol):
    name: str

    def run(self, session: Session) -> dict[str, Any]:
        """Advance ``session`` from t = 0 to the end of the plan; return statistics (``extras``)."""


def max_temperature_change_K(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> float:
    return max(float(np.max(np.abs(np.asarray(a[k]) - np.asarray(b[k])))) for k in COUPLING_COMPONENTS)


@dataclass(frozen=True)
class FixedSteps:
    """NUH (``exchange_steps`` = 1) and UH: N equal intervals, explicit: the mechanics sees the
    temperatures at the end of each interval, the thermal side the friction curve of the last exchange."""

    name: str
    exchange_steps: int

    def run(self, session: Session) -> dict[str, Any]:
        times = session.plan.exchange_times(self.exchange_steps)
        for k in range(self.exchange_steps):
            session.advance(times[k], times[k + 1], balls=k == self.exchange_steps - 1)
        return {"exchanges": self.exchange_steps}


@dataclass(frozen=True)
class Iterative:
    """Fixed exchange steps, each repeated from a saved state of both sides, the thermal side fed the
    friction curve of the previous iteration's mechanics at the interval's end, until the exchanged
    curve (largest change of its torques) and the coupling temperatures change by less than the
    tolerances (a fixed point: implicit coupling); more than ``max_iterations`` is a :class:`SolverFailure`."""

    exchange_steps: int
    torque_tolerance_Nm: float
    temperature_tolerance_K: float
    max_iterations: int
    name: str = "iterative"

    def run(self, session: Session) -> dict[str, Any]:
        times = session.plan.exchange_times(self.exchange_steps)
        iterations = []
        for k in range(self.exchange_steps):
            iterations.append(self._interval(session, times[k], times[k + 1], k == self.exchange_steps - 1))
        return {"exchanges": self.exchange_steps, "iterations": iterations}

    def _interval(self, session: Session, t0: float, t1: float, last: bool) -> int:
        if not session.plan.feeds_back:  # the curve is the measured table whatever the mechanics
            session.advance(t0, t1, balls=last)
            return 1
        snap = session.snapshot()
        guess = session.curve
        previous: Exchange | None = None
        try:
            for i in range(1, self.max_iterations + 1):
                ex = session.advance(t0, t1, balls=last, curve=guess)
                d_torque = float(np.max(np.abs(ex.state.nut_friction_curve_Nm - guess.torques_Nm)))
                d_temp = max_temperature_change_K(ex.temperatures, previous.temperatures) if previous else float("inf")
                if d_torque <= self.torque_tolerance_Nm and d_temp <= self.temperature_tolerance_K:
                    return i
                if i == self.max_iterations:
                    raise SolverFailure(
                        f"iterative coupling did not converge in the exchange interval {t0:g}..{t1:g} s after "
                        f"{i} iterations (coupling.iteration.max_iterations): friction curve residual {d_torque:.3e} N m "
                        f"(tolerance {self.torque_tolerance_Nm:g}), temperature change {d_temp:.3e} K "
                        f"(tolerance {self.temperature_tolerance_K:g})")
                previous = ex
                guess = session.curve
                session.restore(snap)
        finally:
            session.release(snap)
        raise AssertionError("unreachable")


@dataclass(frozen=True)
class Adaptive:
    """Exchange step chosen by step doubling: one step of h against two of h / 2 from the same state;
    the difference in the displacement and preload of the friction load case and in the coupling
    temperatures, against tolerances, accepts (the two halves are kept) or rejects (h halved) the
    step; h grows (x2) when the error is below half the tolerance, within [min_step, max_step]."""

    initial_step_s: float
    min_step_s: float
    max_step_s: float
    displacement_tolerance_m: float
    preload_tolerance_N: float
    temperature_tolerance_K: float
    name: str = "adaptive"

    def error(self, big: Exchange, fine: Exchange) -> float:
        """The step-doubling error relative to the tolerances (<= 1: accepted)."""
        return max(abs(big.state.displacement_m - fine.state.displacement_m) / self.displacement_tolerance_m,
                   abs(big.state.preload_force_N - fine.state.preload_force_N) / self.preload_tolerance_N,
                   max_temperature_change_K(big.temperatures, fine.temperatures) / self.temperature_tolerance_K)

    def run(self, session: Session) -> dict[str, Any]:
        end = session.plan.duration_s
        eps = 1e-9 * max(1.0, end)
        t, h = 0.0, min(self.initial_step_s, end)
        steps, errors, rejected = [], [], 0
        while t < end - eps:
            h = min(h, end - t)
            last = t + h >= end - eps
            t1 = end if last else t + h
            snap = session.snapshot()
            try:
                big = session.advance(t, t1)
                session.restore(snap)
                session.advance(t, 0.5 * (t + t1))
                fine = session.advance(0.5 * (t + t1), t1, balls=last)
                err = self.error(big, fine)
                if err > 1.0 and h > self.min_step_s * (1 + 1e-9):
                    session.restore(snap)
                    rejected += 1
                    h = max(0.5 * h, self.min_step_s)
                    continue
            finally:
                session.release(snap)
            steps.append(t1 - t)
            errors.append(err)
            t = t1
            if err < 0.5:
                h = min(2.0 * h, self.max_step_s)
        return {"exchanges": session.index, "steps_s": steps, "errors": errors, "rejected": rejected}


def algorithm_from_scenario(scenario: Any) -> CouplingAlgorithm:
    """The algorithm and its settings named in ``coupling`` (scenario.py: CouplingSettings)."""
    c = scenario.coupling
    n = scenario.exchange_steps
    if c.algorithm in ("nuh", "uh"):
        return FixedSteps(c.algorithm, n)
    if c.algorithm == "iterative":
        it = c.iteration
        return Iterative(n, it.torque_tolerance_Nm, it.temperature_tolerance_K, it.max_iterations)
    ad = c.adaptive
    increment = scenario.thermal.time_increment_s
    duration = scenario.duration_s
    return Adaptive(initial_step_s=duration / n, min_step_s=ad.min_step_s or 2.0 * increment,
                    max_step_s=ad.max_step_s or duration,
                    displacement_tolerance_m=ad.displacement_tolerance_um * 1e-6,
                    preload_tolerance_N=ad.preload_tolerance_N, temperature_tolerance_K=ad.temperature_tolerance_K)
