"""The plans of the short windows of a long cycle run, sliced from one plan of many increments.

A coupled run advances the thermal model one exchange at a time, at fine coupling one increment per
call; the plan of such a window (:func:`.cycle_plan.build_plan`) is about 0.7 ms of NumPy call
overhead, half the thermal step, for a few numbers. A :class:`Horizon` is the plan of many
increments from a window on; every later window on its increment grid is a slice of it. A run that
goes on past a horizon's end gets one twice as long (from :data:`FIRST_HORIZON_INCREMENTS`, or two
windows, up to :data:`MAX_HORIZON_INCREMENTS`), a window elsewhere a short one again, so the horizons cost at most
about twice the windows they serve, also where windows jump (a rollback, a new grid). The one part that depends on the nut friction torque (which the
master changes at every exchange) is the nut-screw power at the window's quadrature speeds: it is
evaluated per window, on the horizon's quadrature of the torque curve's breakpoints (the curve's
speeds, the same at every exchange).

A slice is the plan of the window on the horizon's time grid, start + k h; a window computed on its
own starts its grid at its own offset. The two grids agree to round-off (exactly where the times are
integer multiples of h, as in the master's runs), so a sliced plan equals a fresh one to about 1e-15
relative (tests/unit/test_thermal_window_plans.py).
"""
from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from ballscrew_rig import UserInputError

from .cycle_heat import PieceQuadrature
from .cycle_plan import CyclePlan, build_plan
from .schedule import CycleHeat, nut_power_per_factor

FIRST_HORIZON_INCREMENTS = 32
"""Increments of the first horizon of a grid."""
MAX_HORIZON_INCREMENTS = 1024
"""Increments of the longest horizon (its build, about 5 ms, is then a few us per one-increment window)."""
SHORT_WINDOW_INCREMENTS = MAX_HORIZON_INCREMENTS // 4
"""Longest window served from a horizon (a horizon holds at least two windows); a longer one is
planned on its own, its overhead shared by its many increments. UH with 180 exchanges over 3 h
(60 increments each) planned every window on its own: 1.6 ms each, a fifth of the run."""
MAX_HORIZONS = 4
"""Horizons kept per process (least recently used dropped first)."""
GRID_TOLERANCE = 8 * np.finfo(float).eps
"""Relative distance of a window's start and end from the horizon's grid below which it is on it."""


def _no_torque(w):
    return np.zeros(np.shape(w))


@dataclass(frozen=True)
class _QuadratureIndex:
    """Where each increment's pieces are in a :class:`PieceQuadrature`: flat pieces
    ``flat_ptr[i]:flat_ptr[i + 1]`` (they are in increment order), ramp sub-pieces
    ``ramp_order[ramp_ptr[i]:ramp_ptr[i + 1]]`` (a stable sort: an increment's sub-pieces keep the
    order in which a plan of the window alone sums them)."""

    flat_ptr: np.ndarray
    ramp_order: np.ndarray
    ramp_ptr: np.ndarray

    @classmethod
    def of(cls, q: PieceQuadrature) -> _QuadratureIndex:
        bins = np.arange(q.increment_s.size + 1)
        order = np.argsort(q.ramp_increment, kind="stable")
        return cls(np.searchsorted(q.flat_increment, bins), order, np.searchsorted(q.ramp_increment[order], bins))

    def window(self, q: PieceQuadrature, j: int, n: int) -> tuple[slice, np.ndarray, PieceQuadrature]:
        """(flat slice, ramp indices, the quadrature of increments j..j+n-1 numbered from 0)."""
        flat = slice(int(self.flat_ptr[j]), int(self.flat_ptr[j + n]))
        ramp = self.ramp_order[self.ramp_ptr[j]:self.ramp_ptr[j + n]]
        return flat, ramp, PieceQuadrature(q.flat_increment[flat] - j, q.flat_speed[flat], q.flat_s[flat],
                                           q.ramp_increment[ramp] - j, q.node_speed[ramp], q.ramp_fraction[ramp],
                                           q.ramp_piece_s[ramp], q.increment_s[j:j + n])


@dataclass(frozen=True)
class Horizon:
    """The plan of ``plan.dts.size`` increments of a cycle from cycle time ``start_s`` [s] (nut power
    of the zero torque: only its quadrature is used) and the per-increment index of its quadratures."""

    start_s: float
    increment_s: float
    plan: CyclePlan
    index: tuple[_QuadratureIndex, ...]

    @classmethod
    def build(cls, system, cycle, start_s: float, breaks: np.ndarray, increments: int) -> Horizon:
        h = float(system.time_increment_s)
        plan = build_plan(system, cycle, increments * h, start_s, _no_torque, breaks)
        return cls(float(start_s), h, plan, tuple(_QuadratureIndex.of(q) for q in plan.heat.quadratures))

    @property
    def increments(self) -> int:
        return int(self.plan.dts.size)

    def continues(self, offset_s: float) -> bool:
        """Whether a window starting at ``offset_s`` [s] starts on this horizon's grid, within it or
        at its end (a run going on past the horizon)."""
        h = self.increment_s
        j = round((offset_s - self.start_s) / h)
        return 0 <= j <= self.increments and \
            abs(self.start_s + j * h - offset_s) <= GRID_TOLERANCE * max(abs(offset_s), h)

    def position_of(self, offset_s: float, duration_s: float) -> tuple[int, int] | None:
        """(first increment, increments) of the window [offset, offset + duration] [s] if it lies on
        the grid of this horizon, else None."""
        h = self.increment_s
        j, n = round((offset_s - self.start_s) / h), round(duration_s / h)
        scale = max(abs(offset_s) + duration_s, h)
        if j < 0 or n < 1 or j + n > self.plan.dts.size:
            return None
        if abs(self.start_s + j * h - offset_s) > GRID_TOLERANCE * scale or abs(n * h - duration_s) > GRID_TOLERANCE * scale:
            return None
        return j, n

    def window(self, j: int, n: int, torque_at) -> CyclePlan:
        """The plan of increments j..j+n-1 with the nut torque ``torque_at`` (vectorised, N m)."""
        p, w = self.plan, slice(j, j + n)
        quads, powers = [], []
        for k, (q, idx, (flat_W, node_W)) in enumerate(zip(p.heat.quadratures, self.index, p.heat.per_factor_W)):
            flat, ramp, qw = idx.window(q, j, n)
            quads.append(qw)
            if k == 2:    # the nut-screw source: the torque of this window
                nut_power = nut_power_per_factor(torque_at)
                powers.append((np.asarray(nut_power(qw.flat_speed), dtype=float),
                               np.asarray(nut_power(qw.node_speed), dtype=float)))
            else:
                powers.append((flat_W[flat], node_W[ramp]))
        speed_power, moving = p.speed_factors
        return CyclePlan(p.dts[w], p.mean_speed[w], p.speed[w], p.position[w], p.path[w], p.speed_samples[w],
                         CycleHeat(tuple(quads), tuple(powers)), (speed_power[w], moving[w]))


_HORIZONS: OrderedDict[tuple, tuple[object, Horizon]] = OrderedDict()
_LOCK = threading.Lock()


def window_plan(system, cycle, duration_s: float, cycle_time_offset_s: float, torque_at, breaks) -> CyclePlan | None:
    """The plan of a short window (at most :data:`SHORT_WINDOW_INCREMENTS` whole increments) of a
    :class:`~ballscrew_rig.PendulumCycle` from a horizon of this cycle (made when none covers the
    window), or None for a window that is not short or not whole increments, or when the horizon
    cannot be made (the nut leaves the travel range within it: the window is then planned, and
    checked, on its own)."""
    h = float(system.time_increment_s)
    n = duration_s / h
    if n > SHORT_WINDOW_INCREMENTS + 0.5 or abs(n - round(n)) > GRID_TOLERANCE * max(n, 1.0) or round(n) < 1:
        return None
    key = (id(system.rig), cycle, h, int(system.nut_path_samples), int(system.speed_samples),
           np.asarray(breaks, dtype=float).tobytes())
    least = 2 * int(round(n))                   # a horizon serves at least two windows
    increments = max(FIRST_HORIZON_INCREMENTS, least)
    with _LOCK:
        entry = _HORIZONS.get(key)
        if entry is not None and entry[0] is system.rig:
            _HORIZONS.move_to_end(key)
            where = entry[1].position_of(cycle_time_offset_s, duration_s)
            if where is not None:
                return entry[1].window(*where, torque_at)
            if entry[1].continues(cycle_time_offset_s):
                increments = max(min(2 * entry[1].increments, MAX_HORIZON_INCREMENTS), least)
    if not math.isfinite(cycle_time_offset_s):
        return None
    try:
        horizon = Horizon.build(system, cycle, cycle_time_offset_s, np.asarray(breaks, dtype=float), increments)
    except UserInputError:
        return None
    with _LOCK:
        _HORIZONS[key] = (system.rig, horizon)   # the entry keeps the rig alive: its id is not reused meanwhile
        _HORIZONS.move_to_end(key)
        while len(_HORIZONS) > MAX_HORIZONS:
            _HORIZONS.popitem(last=False)
    where = horizon.position_of(cycle_time_offset_s, duration_s)
    return None if where is None else horizon.window(*where, torque_at)
