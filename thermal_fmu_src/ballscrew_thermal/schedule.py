"""Per-increment data of a run that depend neither on the temperatures nor on the convection refresh:
heat sources and the speed factors of forced convection, vectorised over all increments at once.

Two discretisations of the sources: an operating cycle (``ThermalModel.simulate``) gives each
increment the mean of every source over the cycle's speed within it (:func:`cycle_sources_W`, exact
for the pendulum profile and a piecewise-linear torque curve); held inputs (``ThermalModel.step``)
give each increment the sources at the held speed and torque (:func:`held_sources_W`)."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ballscrew_rig import UserInputError

from .cycle_heat import PieceQuadrature, SpeedPieces, geometric_breakpoints
from .heat_sources import (fixed_bearing_heat_per_factor_W, fixed_bearing_heat_W, loose_bearing_branch_speed_rad_s,
                           loose_bearing_heat_per_factor_W, loose_bearing_heat_W)
from .nut_paths import NutPaths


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
    paths: NutPaths             # test-nut centre along each increment (S+1 samples) [m]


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
    return CycleHeat.of(system.rig, pieces, nut_torque_Nm, torque_breaks_rad_s).sources_W(system.params)


def nut_power_per_factor(nut_torque_Nm: Callable) -> Callable:
    """P(|omega|) = M_rn(|omega|) |omega| [W] (Eq. 33 at nutScrewFactor 1) of the vectorised torque
    ``nut_torque_Nm`` [N m], checking every torque it evaluates finite and >= 0."""
    def nut_power(w):
        m = np.asarray(nut_torque_Nm(w), dtype=float)
        bad = ~(np.isfinite(m) & (m >= 0))
        if bad.any():
            raise UserInputError(f"simulate 'nut_friction_torque_Nm' = {float(m[bad].flat[0])!r} N m at |omega| "
                                 f"= {np.broadcast_to(w, m.shape)[bad].flat[0]:.6g} rad/s; allowed: finite torques "
                                 ">= 0")
        return m * w
    return nut_power


@dataclass(frozen=True)
class CycleHeat:
    """The sources of :func:`cycle_sources_W` per unit factor: for each of Q_fix, Q_loose, Q_ns its
    quadrature and the source at fixBearingFactor, looseBearingFactor, nutScrewFactor 1 at the
    quadrature's speeds. A function of the rig, the cycle and the torque only; the factors are
    applied last (as in :mod:`ballscrew_thermal.heat_sources`), so :meth:`sources_W` gives the
    bits of evaluating the sources for each parameter set."""

    quadratures: tuple[PieceQuadrature, PieceQuadrature, PieceQuadrature]
    per_factor_W: tuple[tuple[np.ndarray, np.ndarray], ...]     # (flat (F,), nodes (G, 3)) per source

    @classmethod
    def of(cls, rig, pieces: SpeedPieces, nut_torque_Nm, torque_breaks_rad_s) -> "CycleHeat":
        """See :func:`cycle_sources_W` (``nut_torque_Nm`` checked here)."""
        nut_power = nut_power_per_factor(nut_torque_Nm)
        loose_breaks = geometric_breakpoints(loose_bearing_branch_speed_rad_s(rig), pieces.max_speed_rad_s)
        sources = ((lambda w: fixed_bearing_heat_per_factor_W(rig, w), ()),
                   (lambda w: loose_bearing_heat_per_factor_W(rig, w), loose_breaks),
                   (nut_power, torque_breaks_rad_s))
        quads, powers = [], []
        for power, breaks in sources:
            q = pieces.quadrature(breaks)
            quads.append(q)
            powers.append((np.asarray(power(q.flat_speed), dtype=float), np.asarray(power(q.node_speed), dtype=float)))
        return cls(tuple(quads), tuple(powers))

    def sources_W(self, params) -> np.ndarray:
        """(B, 3) Q_fix, Q_loose, Q_ns [W] for the factors of ``params``."""
        factors = (params.fix_bearing_factor, params.loose_bearing_factor, params.nut_screw_factor)
        return np.column_stack([q.mean_W(flat * f, nodes * f)
                                for q, (flat, nodes), f in zip(self.quadratures, self.per_factor_W, factors)])


def convection_speed_factors(system, speed, speed_samples=None) -> tuple[np.ndarray, np.ndarray]:
    """(B, R, kinds) surface speed ** forced exponent and surface speed > 0 of every kind of surface
    (``system.Convection``) at the R speed samples of each increment (``speed_samples`` (B, R)
    [rad/s]; None: the (B,) ``speed``)."""
    ws = np.abs(speed)[:, None] if speed_samples is None else np.abs(speed_samples)   # (B, R)
    spd = ws[:, :, None] * system.convection.kind_scale                                # (B, R, kinds)
    return spd ** system.convection.kind_exponent, spd > 0


def build_schedule(system, speed, position, torque, sources_W, dts, *, path=None, speed_samples=None,
                   speed_factors=None) -> Schedule:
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
        Nut positions along each increment (see ``ThermalSystem.mean_overlap``); None: at rest at
        ``position``.
    speed_samples
        (B, R) omega at equally spaced times of each increment; convection uses the time mean of h
        over them (an increment half dwell, half motion gets half the still, half the moving h).
        None: ``speed``.
    speed_factors
        :func:`convection_speed_factors` of ``speed`` and ``speed_samples`` if the caller has them.
    """
    q_fix, q_loose, q_ns = sources_W.T
    inc = np.column_stack([dts, q_fix, q_loose, 0.5 * q_ns])
    # forced convection: speed^exponent of each (motion, exponent) kind of surface
    speed_power, moving = speed_factors or convection_speed_factors(system, speed, speed_samples)
    # the moving nut's overlaps with the segments are taken from its path in the compiled loop
    paths = NutPaths.of(position[:, None]) if path is None else path
    return Schedule(speed=speed, position=position, torque=torque, q_ns=np.ascontiguousarray(q_ns), inc=inc,
                    speed_power=speed_power, moving=moving, paths=paths)
