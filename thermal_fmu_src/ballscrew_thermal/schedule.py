"""Per-increment data of a run that depend neither on the temperatures nor on the convection refresh:
heat sources and the speed factors of forced convection, vectorised over all increments at once."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .heat_sources import fixed_bearing_heat_W, loose_bearing_heat_W


@dataclass(frozen=True)
class Schedule:
    """B increments, R speed samples per increment, K surface kinds (``system.Convection``)."""

    speed: np.ndarray           # (B,) signed speed omega [rad/s]
    position: np.ndarray        # (B,) nut position [m]
    torque: np.ndarray          # (B,) nut friction torque M_rn [N m]
    q_ns: np.ndarray            # (B,) nut-screw heat Q_ns [W]
    inc: np.ndarray             # (B, 4) kernel.INCREMENT_COLUMNS: dt [s], Q_fix, Q_loose, Q_ns / 2 [W]
    speed_power: np.ndarray     # (B, R, K) surface speed ** forced exponent
    moving: np.ndarray          # (B, R, K) surface speed > 0
    paths: np.ndarray           # (B, S+1) test-nut centre along each increment [m]


def build_schedule(system, speed, position, torque, dts, path=None, speed_samples=None) -> Schedule:
    """The schedule of B increments.

    Parameters
    ----------
    system
        The ``ThermalSystem``.
    speed, position, torque, dts
        (B,) signed speed [rad/s], nut position [m], nut friction torque [N m] (validated by the
        caller), increment lengths [s].
    path
        (B, S+1) nut positions along each increment (see ``ThermalSystem.mean_overlap``); None: at
        rest at ``position``.
    speed_samples
        (B, R) omega at equally spaced times of each increment; convection uses the time mean of h
        over them (an increment half dwell, half motion gets half the still, half the moving h).
        None: ``speed``.
    """
    p, rig = system.params, system.rig
    w = np.abs(speed)
    # heat sources (Eq. 33-35, 46-48)
    q_fix = fixed_bearing_heat_W(rig, p, w)
    q_loose = loose_bearing_heat_W(rig, p, w)
    q_ns = torque * w * p.nut_screw_factor       # Eq. 33
    inc = np.column_stack([dts, q_fix, q_loose, 0.5 * q_ns])
    # forced convection: speed^exponent of each (motion, exponent) kind of surface
    ws = w[:, None] if speed_samples is None else np.abs(speed_samples)            # (B, R)
    spd = ws[:, :, None] * system.convection.kind_scale                             # (B, R, kinds)
    # the moving nut's overlaps with the segments are taken from its path in the compiled loop
    paths = np.ascontiguousarray(position[:, None] if path is None else path, dtype=float)
    return Schedule(speed=speed, position=position, torque=torque, q_ns=q_ns, inc=inc,
                    speed_power=spd ** system.convection.kind_exponent, moving=spd > 0, paths=paths)
