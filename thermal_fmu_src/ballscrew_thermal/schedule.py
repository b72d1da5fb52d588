"""Per-increment data of a run that depend neither on the temperatures nor on the convection refresh:
heat sources and the speed factors of forced convection, vectorised over all increments at once.

Two discretisations of the sources: an operating cycle (``ThermalModel.simulate``) gives each
increment the mean of every source over the cycle's speed within it (:func:`cycle_sources_W`, exact
for the pendulum profile and a piecewise-linear torque curve); held inputs (``ThermalModel.step``)
give each increment the sources at the held speed and torque (:func:`held_sources_W`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ballscrew_rig import UserInputError

from .cycle_heat import SpeedPieces, geometric_breakpoints
from .heat_sources import fixed_bearing_heat_W, loose_bearing_branch_speed_rad_s, loose_bearing_heat_W


@dataclass(frozen=True)
class Schedule:
    """B increments, R speed samples per increment, K surface kinds (``system.Convection``)."""

    speed: np.ndarray           # (B,) signed speed omega [rad/s]
    position: np.ndarray        # (B,) nut position [m]
    torque: np.ndarray          # (B,) nut friction torque M_rn [N m] (held, or Q_ns / (factor mean|omega|))
    q_ns: np.ndarray            # (B,) nut-screw heat Q_ns [W]
    inc: np.ndarray             # (B, 4) kernel.INCREMENT_COLUMNS: dt [s], Q_fix, Q_loose, Q_ns / 2 [W]
    speed_power: np.ndarray     # (B, R, K) surface speed ** forced exponent
    moving: np.ndarray          # (B, R, K) surface speed > 0
    paths: np.ndarray           # (B, S+1) test-nut centre along each increment [m]


def held_sources_W(system, speed: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """(B, 3) Q_fix, Q_loose, Q_ns [W] (Eq. 33-35, 46-48) of increments with the speed [rad/s] and
    the torque [N m] held over each (``ThermalModel.step``, the FMU's external-input mode)."""
    p, rig = system.params, system.rig
    w = np.abs(speed)
    return np.column_stack([fixed_bearing_heat_W(rig, p, w), loose_bearing_heat_W(rig, p, w),
                            torque * w * p.nut_screw_factor])


def cycle_sources_W(system, pieces: SpeedPieces, nut_torque_Nm, torque_breaks_rad_s) -> np.ndarray:
    """(B, 3) Q_fix, Q_loose, Q_ns [W] of increments of an operating cycle: each the mean over the
    increment of the source at the cycle's |omega(t)| (Eq. 33-35, 46-48; quadrature of
    :mod:`ballscrew_thermal.cycle_heat`).

    Parameters
    ----------
    pieces
        The increments' pieces of linear |omega(t)|.
    nut_torque_Nm
        Vectorised M_rn(|omega|) [N m] (checked finite and >= 0 where it is evaluated).
    torque_breaks_rad_s
        Speeds [rad/s] where M_rn has kinks (a friction curve's speeds; empty: none known).
    """
    p, rig = system.params, system.rig

    def nut_power(w):
        m = np.asarray(nut_torque_Nm(w), dtype=float)
        bad = ~(np.isfinite(m) & (m >= 0))
        if bad.any():
            raise UserInputError(f"simulate 'nut_friction_torque_Nm' = {float(m[bad].flat[0])!r} N m at |omega| = "
                                 f"{np.broadcast_to(w, m.shape)[bad].flat[0]:.6g} rad/s; allowed: finite torques >= 0")
        return m * w * p.nut_screw_factor                                            # Eq. 33

    return np.column_stack([
        pieces.mean_power_W(lambda w: fixed_bearing_heat_W(rig, p, w)),
        pieces.mean_power_W(lambda w: loose_bearing_heat_W(rig, p, w),
                            geometric_breakpoints(loose_bearing_branch_speed_rad_s(rig), pieces.max_speed_rad_s)),
        pieces.mean_power_W(nut_power, torque_breaks_rad_s)])


def build_schedule(system, speed, position, torque, sources_W, dts, *, path=None, speed_samples=None) -> Schedule:
    """The schedule of B increments.

    Parameters
    ----------
    system
        The ``ThermalSystem``.
    speed, position, torque, dts
        (B,) signed speed [rad/s], nut position [m], nut friction torque [N m] (what the state's
        inputs report), increment lengths [s].
    sources_W
        (B, 3) Q_fix, Q_loose, Q_ns [W] of each increment (:func:`held_sources_W`,
        :func:`cycle_sources_W`).
    path
        (B, S+1) nut positions along each increment (see ``ThermalSystem.mean_overlap``); None: at
        rest at ``position``.
    speed_samples
        (B, R) omega at equally spaced times of each increment; convection uses the time mean of h
        over them (an increment half dwell, half motion gets half the still, half the moving h).
        None: ``speed``.
    """
    w = np.abs(speed)
    q_fix, q_loose, q_ns = sources_W.T
    inc = np.column_stack([dts, q_fix, q_loose, 0.5 * q_ns])
    # forced convection: speed^exponent of each (motion, exponent) kind of surface
    ws = w[:, None] if speed_samples is None else np.abs(speed_samples)            # (B, R)
    spd = ws[:, :, None] * system.convection.kind_scale                             # (B, R, kinds)
    # the moving nut's overlaps with the segments are taken from its path in the compiled loop
    paths = np.ascontiguousarray(position[:, None] if path is None else path, dtype=float)
    return Schedule(speed=speed, position=position, torque=torque, q_ns=np.ascontiguousarray(q_ns), inc=inc,
                    speed_power=spd ** system.convection.kind_exponent, moving=spd > 0, paths=paths)
