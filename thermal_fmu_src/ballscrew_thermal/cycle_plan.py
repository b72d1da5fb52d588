"""What a ``simulate`` of an operating cycle needs that depends neither on the parameters nor on the
state: the increments, the cycle's speed, position and nut path in each, the per-factor heat of the
sources (:class:`~ballscrew_thermal.schedule.CycleHeat`) and the speed factors of forced convection.

A calibration runs the same cycle of one rig for thousands of parameter sets; all of this was about
a quarter of each run. :func:`cycle_plan` keeps the last :data:`MAX_CACHED_PLANS` plans per process,
keyed by everything they are computed from (the rig object, the cycle's values, the time grid, the
sampling, the torque's values), and only for inputs that are values: a
:class:`~ballscrew_rig.PendulumCycle` (frozen) and a constant torque or a
:class:`~ballscrew_rig.friction_curve.FrictionCurve` (its arrays' bytes); any other cycle or torque
function is planned afresh on every call. A cached plan gives the same bits as a fresh one.
"""
from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ballscrew_rig import PendulumCycle
from ballscrew_rig.friction_curve import FrictionCurve

from .cycle_heat import SpeedPieces
from .inputs import check_positions
from .nut_paths import NutPaths
from .schedule import CycleHeat, convection_speed_factors

MAX_CACHED_PLANS = 4
"""Plans :func:`cycle_plan` keeps per process (least recently used dropped first)."""


@dataclass(frozen=True)
class CyclePlan:
    """B increments of a cycle run (see ``simulate``); arrays shared by every run that uses the plan
    (never written to).

    Attributes
    ----------
    dts
        (B,) increment lengths [s].
    mean_speed, speed, position
        (B,) exact mean |omega| [rad/s] (rounded to 1e-9), with the sign of omega at the midpoint,
        and the nut position at the midpoint [m].
    path, speed_samples
        The nut path of each increment (S + 1 samples [m]) and (B, R) omega samples [rad/s].
    heat
        The per-factor sources of the increments.
    speed_factors
        (speed_power, moving) of forced convection at ``speed_samples``.
    """

    dts: np.ndarray
    mean_speed: np.ndarray
    speed: np.ndarray
    position: np.ndarray
    path: NutPaths
    speed_samples: np.ndarray
    heat: CycleHeat
    speed_factors: tuple[np.ndarray, np.ndarray]


def build_plan(system, cycle, duration_s: float, cycle_time_offset_s: float, torque_at, breaks) -> CyclePlan:
    """The plan of ``cycle`` over ``duration_s`` [s] from cycle time ``cycle_time_offset_s`` [s] on
    the increments of ``system``, with the nut torque ``torque_at`` (kinks at ``breaks`` [rad/s]).

    Raises
    ------
    UserInputError
        The nut leaves the rig's travel range; a torque that is not finite and >= 0.
    """
    h = system.time_increment_s
    n_inc = int(math.ceil(duration_s / h - 1e-9))
    local = np.minimum(np.arange(n_inc + 1) * h, duration_s)
    dts = np.diff(local)
    # cycle time: 0 at the start of the call, plus the offset
    tc = local + float(cycle_time_offset_s)
    angle = np.asarray(cycle.angle_travelled(tc), dtype=float)
    # rounded to 1e-9 rad/s so that equal speeds (cruise, dwell) compare equal despite round-off
    mean_speed = np.round(np.diff(angle) / dts, 9)
    mid = 0.5 * (tc[:-1] + tc[1:])
    frac = np.arange(system.nut_path_samples + 1) / system.nut_path_samples
    sub = (np.arange(system.speed_samples) + 0.5) / system.speed_samples
    # one call of the cycle per quantity for all the times it is wanted at (elementwise: the same
    # values as one call per set of times)
    positions = np.asarray(cycle.nut_position(np.concatenate([mid, (tc[:-1, None] + dts[:, None] * frac).ravel()])),
                           dtype=float)
    speeds = np.asarray(cycle.spindle_speed(np.concatenate([mid, (tc[:-1, None] + dts[:, None] * sub).ravel()])),
                        dtype=float)
    sign = np.sign(speeds[:n_inc])
    speed = np.where(sign < 0, -mean_speed, mean_speed)
    position = positions[:n_inc]
    path = positions[n_inc:].reshape(n_inc, frac.size)
    speed_samples = speeds[n_inc:].reshape(n_inc, sub.size)
    check_positions(path.ravel(), system.nuts.position_range_m)
    heat = CycleHeat.of(system.rig, SpeedPieces.of_cycle(cycle, tc), torque_at, breaks)
    return CyclePlan(dts, mean_speed, speed, position, NutPaths.of(path), speed_samples, heat,
                     convection_speed_factors(system, speed, speed_samples))


_PLANS: OrderedDict[tuple, tuple[object, CyclePlan]] = OrderedDict()
_LOCK = threading.Lock()


def _torque_key(nut_friction_torque_Nm) -> tuple | None:
    """A value key of a constant torque or a FrictionCurve; None for a function (not cached)."""
    if isinstance(nut_friction_torque_Nm, FrictionCurve):
        return ("curve", np.asarray(nut_friction_torque_Nm.speeds_rad_s, dtype=float).tobytes(),
                np.asarray(nut_friction_torque_Nm.torques_Nm, dtype=float).tobytes())
    if isinstance(nut_friction_torque_Nm, (int, float, np.floating, np.integer)):
        return ("constant", float(nut_friction_torque_Nm))
    return None


def cycle_plan(system, cycle, duration_s: float, cycle_time_offset_s: float, nut_friction_torque_Nm, torque_at,
               breaks) -> CyclePlan:
    """:func:`build_plan`, from the per-process cache when the inputs are values (module docstring).

    ``nut_friction_torque_Nm`` is what the caller gave ``simulate``; ``torque_at`` and ``breaks``
    are its vectorised function and kinks.
    """
    torque = _torque_key(nut_friction_torque_Nm)
    if torque is None or type(cycle) is not PendulumCycle:
        return build_plan(system, cycle, duration_s, cycle_time_offset_s, torque_at, breaks)
    key = (id(system.rig), cycle, float(system.time_increment_s), float(duration_s), float(cycle_time_offset_s),
           int(system.nut_path_samples), int(system.speed_samples), torque)
    with _LOCK:
        entry = _PLANS.get(key)
        if entry is not None and entry[0] is system.rig:
            _PLANS.move_to_end(key)
            return entry[1]
    plan = build_plan(system, cycle, duration_s, cycle_time_offset_s, torque_at, breaks)
    with _LOCK:
        _PLANS[key] = (system.rig, plan)      # the entry keeps the rig alive: its id is not reused meanwhile
        while len(_PLANS) > MAX_CACHED_PLANS:
            _PLANS.popitem(last=False)
    return plan
