"""The tolerance tube around a reference time series (csv-compare / funnel)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TubeCheck:
    """The tube at the candidate's points and which of them lie outside.

    Attributes
    ----------
    time_s
        Candidate times [s].
    lower, upper
        The tube's bounds at those times (NaN where the reference does not reach: outside its time
        range by more than ``dt``).
    outside
        True where the candidate point lies outside the tube (or outside the reference's time range).
    excess
        How far each point lies outside (0 inside; inf outside the reference's time range).
    """

    time_s: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    outside: np.ndarray
    excess: np.ndarray

    @property
    def passed(self) -> bool:
        return not bool(self.outside.any())

    @property
    def first_outside_s(self) -> float | None:
        """Time of the first candidate point outside the tube [s], or None."""
        idx = np.flatnonzero(self.outside)
        return float(self.time_s[idx[0]]) if idx.size else None


def _sparse_table(values: np.ndarray, op: np.ufunc) -> list[np.ndarray]:
    """Level k holds ``op`` over every window of 2**k consecutive values."""
    levels = [values]
    width = 1
    while 2 * width <= values.size:
        prev = levels[-1]
        levels.append(op(prev[:-width], prev[width:]))
        width *= 2
    return levels


def _range_reduce(levels: list[np.ndarray], start: np.ndarray, stop: np.ndarray, op: np.ufunc,
                  empty: float) -> np.ndarray:
    """``op`` over ``values[start:stop]`` for each pair (``empty`` where the range is empty)."""
    out = np.full(start.shape, empty)
    length = stop - start
    nonempty = length > 0
    k = np.zeros_like(length)
    k[nonempty] = np.floor(np.log2(length[nonempty])).astype(length.dtype)
    for level in np.unique(k[nonempty]):
        sel = nonempty & (k == level)
        table = levels[int(level)]
        out[sel] = op(table[start[sel]], table[stop[sel] - (1 << int(level))])
    return out


def tube_bounds(t_ref: np.ndarray, y_ref: np.ndarray, t_query: np.ndarray, dt: float, dy: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bound of the tube at ``t_query``.

    The Modelica Association's csv-compare and LBNL's funnel (used for the FMI cross-check results)
    put a rectangle of half-width ``dt`` in time and half-height ``dy`` in value around every reference
    point and take the envelope of those rectangles along the reference curve, linear between points,
    as the tube; a candidate passes when every one of its points lies inside. For a reference that is
    linear between its points, that envelope is exactly the Minkowski sum of the curve and the
    rectangle, whose vertical section at time ``t`` is

        [min(y_ref over [t - dt, t + dt]) - dy,  max(y_ref over [t - dt, t + dt]) + dy]

    (the curve is continuous, so the section is one interval). Where the reference rises, the upper
    bound is the curve shifted left by ``dt`` (the upper-left rectangle corners) and the lower bound the
    curve shifted right (the lower-right corners), as funnel selects corners by the sign of the slope;
    at a local extremum the window holds the extremum, which replaces funnel's intersection points.
    A window extremum is the larger or smaller of the curve at the window's two ends and at the
    reference points inside, found here by a sparse table (O(n log n) set-up, O(1) per query).

    Parameters
    ----------
    t_ref, y_ref
        Reference points, times non-decreasing [s] (a repeated time is a jump, as in an event).
    t_query
        Times at which to evaluate the tube [s].
    dt
        Half-width of the rectangles in time [s], >= 0.
    dy
        Half-height of the rectangles in value (the quantity's unit), >= 0.

    Returns
    -------
    lower, upper
        NaN where ``[t - dt, t + dt]`` does not meet the reference's time range.
    """
    t_ref, y_ref, t_query = (np.asarray(a, dtype=float) for a in (t_ref, y_ref, t_query))
    a = np.maximum(t_query - dt, t_ref[0])
    b = np.minimum(t_query + dt, t_ref[-1])
    reached = a <= b
    a, b = np.where(reached, a, t_ref[0]), np.where(reached, b, t_ref[0])
    ends = np.stack([np.interp(a, t_ref, y_ref), np.interp(b, t_ref, y_ref)])
    start = np.searchsorted(t_ref, a, side="left")   # first reference point at or after a
    stop = np.searchsorted(t_ref, b, side="right")   # one past the last point at or before b
    hi = np.maximum(ends.max(axis=0), _range_reduce(_sparse_table(y_ref, np.maximum), start, stop,
                                                    np.maximum, -np.inf))
    lo = np.minimum(ends.min(axis=0), _range_reduce(_sparse_table(y_ref, np.minimum), start, stop,
                                                    np.minimum, np.inf))
    return np.where(reached, lo - dy, np.nan), np.where(reached, hi + dy, np.nan)


def check_tube(t_ref: np.ndarray, y_ref: np.ndarray, t_cand: np.ndarray, y_cand: np.ndarray, *,
               dt: float, dy: float) -> TubeCheck:
    """Which candidate points lie outside the tube around the reference.

    A point on a bound is inside. A NaN candidate value is outside unless the reference window
    holds only NaN too (both undefined). Parameters as :func:`tube_bounds`; ``t_cand``, ``y_cand``
    are the candidate's points.
    """
    t_cand, y_cand = np.asarray(t_cand, dtype=float), np.asarray(y_cand, dtype=float)
    lower, upper = tube_bounds(t_ref, y_ref, t_cand, dt, dy)
    unreached = np.isnan(lower) & np.isnan(upper)
    with np.errstate(invalid="ignore"):
        excess = np.maximum.reduce([lower - y_cand, y_cand - upper, np.zeros_like(y_cand)])
    both_nan = np.isnan(y_cand) & np.isnan(upper) & ~unreached
    undefined = (np.isnan(y_cand) | np.isnan(excess)) & ~both_nan
    excess = np.where(unreached | undefined, np.inf, np.where(both_nan, 0.0, excess))
    return TubeCheck(time_s=t_cand, lower=lower, upper=upper, outside=excess > 0, excess=excess)
