"""Heat of the speed-dependent sources over the increments of an operating cycle (issue 11 item 4).

A source of power P(|omega|) [W] (nut-screw M_rn(|omega|) |omega| nutScrewFactor, Eq. 33; the
bearings, Eq. 34, 35 and 46-48) delivers over an increment [t_a, t_b] the energy

    E = integral_{t_a}^{t_b} P(|omega(t)|) dt,

and the increment's source is its mean power E / (t_b - t_a) (so the energy of the run is the
cycle's whatever the increment). The quadrature:

1. the increment is cut at the cycle's speed knots (``cycle.speed_knots_s``: start and end of each
   ramp, cruise, dwell), so |omega(t)| is linear in t on every piece;
2. each piece is cut again where |omega| crosses a breakpoint of P (the speeds of a
   :class:`~ballscrew_rig.friction_curve.FrictionCurve`, the Palmgren branch speed of the loose
   bearings), so P is smooth on every sub-piece;
3. 3-point Gauss-Legendre on every sub-piece.

The breakpoints of a source that is smooth but not polynomial (the loose bearings' |omega|^(5/3))
are refined geometrically (:func:`geometric_breakpoints`) so that no sub-piece spans more than a
speed ratio of :data:`SMOOTH_SPEED_RATIO`.

Why this is exact: on a sub-piece omega is linear in t and a piecewise-linear torque curve is linear
in omega, so M(omega) omega is a quadratic in t; Gauss-Legendre with n points integrates polynomials
of degree 2n - 1 exactly (3 points: degree 5). Constant torque and the fixed bearing (linear in
|omega|) are exact too. The loose bearings' |omega|^(5/3) branch is analytic on its sub-pieces
(|omega| >= the branch speed > 0 there); with sub-pieces at most 25 % apart in speed the 3-point
rule's relative error is below 1e-9 (3e-4 on one piece from the branch speed to 500 rpm). A torque
given as a plain function of |omega| has no known breakpoints: it is integrated per piece of step 1
(exact for a polynomial torque of degree <= 4; for a piecewise-linear one with unknown kinks the
error is that of the few sub-pieces that contain a kink).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

_X, _W = np.polynomial.legendre.leggauss(3)
GAUSS_NODES = 0.5 * (_X + 1.0)
"""3-point Gauss-Legendre nodes on [0, 1]."""
GAUSS_WEIGHTS = 0.5 * _W
"""Their weights (sum 1)."""

SMOOTH_SPEED_RATIO = 1.25
"""Largest ratio of the end speeds of a sub-piece of a smooth non-polynomial source."""


def geometric_breakpoints(start_rad_s: float, stop_rad_s: float, ratio: float = SMOOTH_SPEED_RATIO) -> np.ndarray:
    """start, start r, start r^2, ... up to the first one >= stop [rad/s] (start > 0): breakpoints
    that keep every sub-piece of a smooth source within the speed ratio r."""
    n = max(0, math.ceil(math.log(max(stop_rad_s, start_rad_s) / start_rad_s) / math.log(ratio)))
    return start_rad_s * ratio ** np.arange(n + 1)


@dataclass(frozen=True)
class SpeedPieces:
    """The pieces of B consecutive increments on which |omega(t)| is linear in t.

    Attributes
    ----------
    increment
        (P,) index of the increment each piece belongs to.
    duration_s
        (P,) length of each piece [s] (the lengths of an increment's pieces sum to it).
    start_speed, end_speed
        (P,) |omega| at the start and the end of each piece [rad/s].
    increment_s
        (B,) the increments' lengths [s].
    """

    increment: np.ndarray
    duration_s: np.ndarray
    start_speed: np.ndarray
    end_speed: np.ndarray
    increment_s: np.ndarray

    @property
    def max_speed_rad_s(self) -> float:
        """The highest |omega| of the increments [rad/s]."""
        return float(max(self.start_speed.max(initial=0.0), self.end_speed.max(initial=0.0)))

    @classmethod
    def of_cycle(cls, cycle, edges_s: np.ndarray) -> "SpeedPieces":
        """The pieces of the increments between consecutive ``edges_s`` (B + 1 cycle times [s],
        increasing) of ``cycle`` (``spindle_speed(t)``, ``speed_knots_s(t0, t1)``)."""
        edges = np.asarray(edges_s, dtype=float)
        knots = np.asarray(cycle.speed_knots_s(float(edges[0]), float(edges[-1])), dtype=float)
        times = np.sort(np.concatenate([edges, knots]), kind="stable")
        n = edges.size - 1
        increment = np.minimum(np.searchsorted(edges, times[:-1], side="right") - 1, n - 1)
        speed = np.abs(np.asarray(cycle.spindle_speed(times), dtype=float))
        return cls(increment, np.diff(times), speed[:-1], speed[1:], np.diff(edges))

    def mean_power_W(self, power_W: Callable[[np.ndarray], np.ndarray], breakpoints_rad_s=()) -> np.ndarray:
        """(B,) mean of ``power_W(|omega(t)|)`` [W] over each increment (the time integral / length).

        Parameters
        ----------
        power_W
            Vectorised P(|omega|) [W] of |omega| [rad/s] (any array shape).
        breakpoints_rad_s
            Increasing speeds [rad/s] where P has a kink or a jump (step 2 of the module docstring).
        """
        w0, w1, dur = self.start_speed, self.end_speed, self.duration_s
        piece, f0, f1 = self._sub_pieces(np.asarray(breakpoints_rad_s, dtype=float))
        frac = f0[:, None] + (f1 - f0)[:, None] * GAUSS_NODES[None, :]
        speed = w0[piece, None] + (w1 - w0)[piece, None] * frac
        energy = (np.asarray(power_W(speed), dtype=float) @ GAUSS_WEIGHTS) * (f1 - f0) * dur[piece]
        return np.bincount(self.increment[piece], energy, minlength=self.increment_s.size) / self.increment_s

    def _sub_pieces(self, breaks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(piece index, start fraction, end fraction) of the sub-pieces between the breakpoints
        that |omega| crosses within each piece (fractions of the piece's length)."""
        w0, w1 = self.start_speed, self.end_speed
        n = w0.size
        if breaks.size == 0:
            return np.arange(n), np.zeros(n), np.ones(n)
        lo = np.searchsorted(breaks, np.minimum(w0, w1), side="right")
        count = np.maximum(np.searchsorted(breaks, np.maximum(w0, w1), side="left") - lo, 0)
        crossing_piece = np.repeat(np.arange(n), count)
        first = np.cumsum(count) - count
        j = np.arange(crossing_piece.size) - first[crossing_piece] + lo[crossing_piece]
        frac = (breaks[j] - w0[crossing_piece]) / (w1 - w0)[crossing_piece]
        pid = np.concatenate([np.arange(n), np.arange(n), crossing_piece])
        fr = np.concatenate([np.zeros(n), np.ones(n), frac])
        order = np.lexsort((fr, pid))
        pid, fr = pid[order], fr[order]
        same = pid[1:] == pid[:-1]
        return pid[:-1][same], fr[:-1][same], fr[1:][same]
