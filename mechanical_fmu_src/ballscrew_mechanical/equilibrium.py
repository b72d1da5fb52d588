"""Equilibrium of the condensed ball-screw drive: ball forces, tangent, Newton iteration (thesis §2.3.1, Fig. 10).

The residual is r(u) = f - K u - f_balls(u) on the retained DOFs (reduced by the rigid-body map T
with ``body_model: rigid_axial``), its tangent K + sum over balls of coef^T (dQe/dDelta) coef; all
balls are evaluated at once (:func:`.balls.evaluate_balls`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from . import ball_kernel
from .balls import evaluate_balls
from .banded_tangent import BandedFactor, band_layout

POLISH_STEPS = 3
"""Accepted steps after the force criterion at most (:func:`solve_equilibrium`): each gains about
1e-6 there, so one or two reach the round-off floor from the force tolerance."""
POLISH_FLOOR_N = 3e-9
"""Largest residual [N] below which polishing stops: the round-off floor of the residual is a few
1e-10 N cold and up to 2e-9 N warm (forces of 1e3..1e5 N; an exchange solve of the WZL rig after
25 min at 500 rpm), and 3e-9 N through the softest retained path (the spindle's twist, ~5e-8 m/N
as thread displacement) is 1.5e-16 m, 1e-10 of the displacements reported."""
CONTRACTION = 0.1
"""Residual-norm ratio a polishing step must reach."""


class ConvergenceError(RuntimeError):
    """A load step whose Newton iteration did not reach the force criterion, or a Static Explicit
    result whose equilibrium residual exceeds ``explicit_residual_tolerance_N``."""


@dataclass
class SolverCounts:
    """Work counters of the equilibrium iterations (for benchmarks and tests)."""

    residuals: int = 0
    """Residual evaluations (each evaluates every ball once)."""
    factorisations: int = 0
    """Tangent assemblies and Cholesky factorisations."""
    iterations: int = 0
    """Newton steps taken before the force criterion (as ``MechanicalResult.iterations``)."""
    polish_steps: int = 0


class TangentFactor:
    """Cholesky factor of the (reduced) tangent K + J_balls; a damped least-squares fallback when
    the tangent is not positive definite (a ball set that lost all contact in one direction)."""

    def __init__(self, J: np.ndarray, T: np.ndarray | None) -> None:
        self.T = T
        if T is not None:
            J = T.T @ J @ T
        self._cho = None
        try:
            self._cho = sla.cho_factor(J, check_finite=False)
        except (np.linalg.LinAlgError, ValueError):
            self._J = J + np.eye(len(J)) * 1e-9 * np.max(np.abs(np.diag(J)))

    def step(self, rq: np.ndarray) -> np.ndarray:
        """The displacement step du for the (reduced) residual ``rq``."""
        if self._cho is not None:
            dq = sla.cho_solve(self._cho, rq, check_finite=False)
        else:
            dq = np.linalg.lstsq(self._J, rq, rcond=None)[0]
        return dq if self.T is None else self.T @ dq


def ball_forces(cfg, u: np.ndarray, tangent: bool):
    """Ball state, ball forces on the retained DOFs and (``tangent``) their tangent at ``u``."""
    delta = np.empty((cfg.balls.n, 3))
    ball_kernel.relative_displacements(cfg.coef, cfg.idx, u, delta)
    if cfg.thermal_delta is not None:
        delta = delta + cfg.thermal_delta
    st = evaluate_balls(cfg.balls, delta)
    f = np.empty(len(u))
    ball_kernel.scatter_ball_forces(cfg.coef, cfg.idx, st.force_on_ball_pair, f)
    if not tangent:
        return st, f, None
    return st, f, ball_tangent(cfg, st)


def ball_tangent(cfg, st, stiffness: np.ndarray | None = None) -> np.ndarray:
    """Sum over balls of coef^T (dQe/dDelta) coef on the R x R retained DOFs, added to a copy of
    ``stiffness`` (R x R) when given."""
    nR = len(cfg.R)
    J = np.zeros((nR, nR)) if stiffness is None else np.array(stiffness, dtype=float, order="C")
    ball_kernel.add_ball_tangent(J, cfg.coef, cfg.idx, st.tangent)
    return J


@dataclass
class LoadStep:
    """One load step: the configuration, the linear stiffness and the constant load."""

    cfg: object
    K: np.ndarray
    f_const: np.ndarray
    counts: SolverCounts

    def residual(self, u: np.ndarray):
        """(reduced residual, ball state) at ``u``."""
        self.counts.residuals += 1
        st, fb, _ = ball_forces(self.cfg, u, False)
        r = self.f_const - self.K @ u - fb
        return (r if self.cfg.T is None else self.cfg.T.T @ r), st

    def factor(self, st) -> TangentFactor | BandedFactor:
        """The factor of the tangent at ball state ``st``: band Cholesky in the configuration's band
        order (:mod:`.banded_tangent`), the dense :class:`TangentFactor` for a rigid-body map or a
        tangent that is not positive definite."""
        self.counts.factorisations += 1
        cfg = self.cfg
        if cfg.T is None:
            layout = band_layout(cfg)
            band, border = layout.stiffness_parts(self.K)
            ball_kernel.add_ball_tangent_band(band, border, (layout.half_bandwidth, layout.interior), cfg.coef,
                                              layout.ball_positions, st.tangent)
            try:
                return BandedFactor(band, border, layout)
            except np.linalg.LinAlgError:
                pass
        return TangentFactor(ball_tangent(cfg, st, self.K), cfg.T)


def solve_equilibrium(problem: LoadStep, u0: np.ndarray, label: str, *, tolerance_N: float, max_iterations: int,
                      factor: TangentFactor | BandedFactor | None = None, polish: bool = True):
    """Newton iteration of one load step from ``u0``, optionally with the factor of the previous
    load step; ``polish`` False for an intermediate load step (only a start vector for the next
    one, which is polished: its result does not depend on where it started).

    - Newton-Raphson with a backtracking line search on the residual norm until the force
      criterion ``tolerance_N`` (largest residual component), the tangent factorised at every
      iterate but the first of a load step that has the previous load step's factor (taken at its
      converged state, this step's start). Full Newton rather than modified Newton (a factor kept
      over several steps, Dennis & Schnabel, Numerical Methods for Unconstrained Optimization, §6.1):
      a factorisation (tangent assembly and band Cholesky of the condensed tangent,
      :mod:`.banded_tangent`, 0.25 ms for the WZL rig) costs less than a residual evaluation (the
      compiled ball contacts, 0.36 ms), and a factor kept from the start of an exchange's solve
      gains only 1e-2..1e-3 per step where a fresh one gains 1e-6;
    - past the force criterion, up to ``POLISH_STEPS`` more steps while each cuts the residual norm
      tenfold, until the largest residual is below ``POLISH_FLOOR_N``: converged to round-off, so a
      solve after other solves and one on a fresh model agree (to about 1e-12 relative). Each
      polish step factorises at its iterate too: from the force tolerance a fresh factor reaches the
      floor in one step (the tangent leaves out the change of the Hertz constant with the contact
      angle, which limits a step to about 1e-6), a factor kept from the solve's first step gains
      only 1e-2..1e-3 per step.

    The factor is passed from one load step to the next within a solve, never kept between
    solves: a solve is a function of the model's warm-start state, so a restored state reproduces
    the next solve bit for bit. Returns u, ball state, iterations, largest residual [N] and the last
    factor. Raises :class:`ConvergenceError` naming the load step, the iterations and the residual.
    """
    u = u0.copy()
    rq, st = problem.residual(u)
    for it in range(max_iterations + 1):
        res = float(np.max(np.abs(rq)))
        if res <= tolerance_N:
            if polish:
                u, st, rq, factor = _polish(problem, u, st, rq, factor)
            return u, st, it, float(np.max(np.abs(rq))), factor
        if not math.isfinite(res):  # a NaN residual never recovers: fail now, not after all iterations
            raise ConvergenceError(f"mechanical model: {label} did not converge: residual {res} after {it} "
                                   f"Newton iterations (non-finite; nut position {problem.cfg.nut_position_m:.4f} m)")
        if it == max_iterations:
            break
        norm0 = np.linalg.norm(rq)
        if it > 0 or factor is None:   # the first step may use the previous load step's factor
            factor = problem.factor(st)
        u, st, rq = _line_search(problem, u, factor.step(rq), norm0)
        problem.counts.iterations += 1
    raise ConvergenceError(
        f"mechanical model: {label} did not converge: {max_iterations} Newton iterations, "
        f"residual {res:.4g} N > force tolerance {tolerance_N:g} N "
        f"(nut position {problem.cfg.nut_position_m:.4f} m)")


def _line_search(problem: LoadStep, u, du, norm0):
    """Backtracking on the residual norm (Armijo, factor 1e-4; at most 30 halvings)."""
    t = 1.0
    for _ in range(30):
        rq_new, st_new = problem.residual(u + t * du)
        if np.linalg.norm(rq_new) <= (1 - 1e-4 * t) * norm0:
            break
        t *= 0.5
    return u + t * du, st_new, rq_new


def _polish(problem: LoadStep, u, st, rq, factor):
    """Newton steps past the force criterion (:func:`solve_equilibrium`), each with the factor at its
    iterate: each must cut the residual norm tenfold or end below ``POLISH_FLOOR_N``, else the
    polish stops (round-off). Returns u, ball state, residual and the last factor."""
    accepted = 0
    while accepted < POLISH_STEPS and float(np.max(np.abs(rq))) > POLISH_FLOOR_N:
        factor = problem.factor(st)
        u_new = u + factor.step(rq)
        rq_new, st_new = problem.residual(u_new)
        norm, norm_new = np.linalg.norm(rq), np.linalg.norm(rq_new)
        # tenfold, or a gain that reaches the round-off floor (there no step gains tenfold)
        if norm_new < CONTRACTION * norm or (norm_new < norm and float(np.max(np.abs(rq_new))) <= POLISH_FLOOR_N):
            u, st, rq = u_new, st_new, rq_new
            accepted += 1
            problem.counts.polish_steps += 1
        else:
            break   # a Newton step no longer gains: round-off
    return u, st, rq, factor


def newton(cfg, K: np.ndarray, f_const: np.ndarray, u0: np.ndarray, label: str, *, options, counts: SolverCounts,
           max_iterations: int | None = None, factor: TangentFactor | BandedFactor | None = None, polish: bool = True):
    """:func:`solve_equilibrium` of one load step with the tolerance and iteration limit of the
    :class:`.options.MechanicalOptions` ``options`` (``max_iterations`` overrides the latter)."""
    return solve_equilibrium(LoadStep(cfg, K, f_const, counts), u0, label, tolerance_N=options.force_tolerance_N,
                             factor=factor, polish=polish,
                             max_iterations=options.max_iterations if max_iterations is None else max_iterations)
