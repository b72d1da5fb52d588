"""Heat of the speed-dependent sources over the increments of an operating cycle.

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
        q = self.quadrature(breakpoints_rad_s)
        return q.mean_W(np.asarray(power_W(q.flat_speed), dtype=float), np.asarray(power_W(q.node_speed), dtype=float))

    def quadrature(self, breakpoints_rad_s=()) -> "PieceQuadrature":
        """The speeds at which :meth:`mean_power_W` evaluates a source with kinks at
        ``breakpoints_rad_s`` [rad/s], and its weights (a function of the cycle only: a caller
        running many parameter sets on one cycle keeps it)."""
        w0, w1, dur = self.start_speed, self.end_speed, self.duration_s
        # pieces at constant speed (cruise, dwell): P(omega) times the length
        flat = np.flatnonzero(w0 == w1)
        # ramps: Gauss-Legendre on the sub-pieces between the breakpoints
        piece, f0, f1 = self._ramp_sub_pieces(np.asarray(breakpoints_rad_s, dtype=float))
        frac = f0[:, None] + (f1 - f0)[:, None] * GAUSS_NODES[None, :]
        speed = w0[piece, None] + (w1 - w0)[piece, None] * frac
        return PieceQuadrature(self.increment[flat], w0[flat], dur[flat], self.increment[piece], speed,
                               np.abs(f1 - f0), dur[piece], self.increment_s)

    def _ramp_sub_pieces(self, breaks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(piece index, start fraction, end fraction) of the sub-pieces of the pieces of changing
        speed, cut where |omega| crosses a breakpoint (fractions of the piece's length; a sub-piece
        of a decelerating piece runs from the larger fraction to the smaller, which the symmetric
        Gauss rule does not mind: ``mean_power_W`` takes the length's magnitude)."""
        ramps = np.flatnonzero(self.start_speed != self.end_speed)
        w0, w1 = self.start_speed[ramps], self.end_speed[ramps]
        lo = np.searchsorted(breaks, np.minimum(w0, w1), side="right")
        count = np.maximum(np.searchsorted(breaks, np.maximum(w0, w1), side="left") - lo, 0)
        whole = count == 0
        cut = np.flatnonzero(~whole)
        # each cut piece: the nodes 0, its crossings in increasing speed, 1 (reversed: 1 ... 0 when
        # decelerating); consecutive nodes bound a sub-piece
        size = count[cut] + 2
        first = np.cumsum(size) - size
        owner = np.repeat(np.arange(cut.size), size)
        k = np.arange(size.sum()) - first[owner]                     # 0 .. count + 1 within a piece
        # breakpoint of the crossing node k (k = 1 .. count; clipped at the end nodes, whose value is not used)
        j = np.minimum(lo[cut][owner] + np.clip(k - 1, 0, None), max(breaks.size - 1, 0))
        a, b = w0[cut][owner], w1[cut][owner]
        start = np.where(b > a, 0.0, 1.0)
        node = np.where(k == 0, start, np.where(k == size[owner] - 1, 1.0 - start, (breaks[j] - a) / (b - a)))
        same = owner[1:] == owner[:-1]
        n_whole = int(whole.sum())
        return (np.concatenate([ramps[whole], ramps[cut][owner[:-1][same]]]),
                np.concatenate([np.zeros(n_whole), node[:-1][same]]),
                np.concatenate([np.ones(n_whole), node[1:][same]]))


@dataclass(frozen=True)
class PieceQuadrature:
    """The quadrature of :meth:`SpeedPieces.mean_power_W` for one set of breakpoints: F flat pieces,
    G ramp sub-pieces of B increments.

    Attributes
    ----------
    flat_increment, flat_speed, flat_s
        (F,) increment, |omega| [rad/s] and length [s] of each piece at constant speed.
    ramp_increment
        (G,) increment of each ramp sub-piece.
    node_speed
        (G, 3) |omega| at the Gauss nodes of each sub-piece [rad/s].
    ramp_fraction, ramp_piece_s
        (G,) the sub-piece's share of its piece [-] and the piece's length [s].
    increment_s
        (B,) the increments' lengths [s].
    """

    flat_increment: np.ndarray
    flat_speed: np.ndarray
    flat_s: np.ndarray
    ramp_increment: np.ndarray
    node_speed: np.ndarray
    ramp_fraction: np.ndarray
    ramp_piece_s: np.ndarray
    increment_s: np.ndarray

    def mean_W(self, flat_W: np.ndarray, node_W: np.ndarray) -> np.ndarray:
        """(B,) mean power [W] of each increment from P at ``flat_speed`` (F,) and at ``node_speed``
        (G, 3) [W]."""
        n = self.increment_s.size
        energy = np.zeros(n)
        energy += np.bincount(self.flat_increment, flat_W * self.flat_s, minlength=n)
        ramp = (node_W @ GAUSS_WEIGHTS) * self.ramp_fraction * self.ramp_piece_s
        energy += np.bincount(self.ramp_increment, ramp, minlength=n)
        return energy / self.increment_s
