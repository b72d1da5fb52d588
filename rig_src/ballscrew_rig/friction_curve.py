"""The nut friction torque curve exchanged between the two models, defined once.

The mechanical side returns the nut friction torque at a fixed set of spindle speeds for its
current contact state; the thermal side interpolates that curve at the speed of every sub-sample of
every increment. The speeds are a property of the rig (fixed when an FMU is built): the measured
Stribeck table's own speeds, so that the sampled measured curve is that table exactly (both are
piecewise linear with the same breakpoints), refined to at most 100 rpm apart up to the table's
last speed and 250 rpm apart beyond it up to the largest speed a scenario may ask for.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .units import RPM_TO_RAD_S

MAX_SCENARIO_SPEED_RPM = 10000.0
"""The largest ``operating_cycle.max_speed_rpm`` a scenario may set (its schema bound)."""
TABLE_SPACING_RPM = 100.0
"""Largest gap between curve speeds within the measured table [rpm]."""
BEYOND_TABLE_SPACING_RPM = 250.0
"""Largest gap between curve speeds beyond the measured table [rpm]."""
FRICTION_CURVE_VARIABLE = "nut_friction_curve"
"""FMI name stem: the mechanical FMU's outputs and the thermal FMU's inputs
``nut_friction_curve.torque[k]`` (k = 1..K) at the speeds ``nut_friction_curve.speed[k]``."""


def _refine(lo: float, hi: float, spacing: float) -> np.ndarray:
    n = max(1, int(np.ceil((hi - lo) / spacing - 1e-9)))
    return np.linspace(lo, hi, n + 1)


def friction_curve_speeds_rpm(table_speeds_rpm) -> np.ndarray:
    """The K curve speeds [rpm] for a measured table's speeds (strictly increasing, >= 0)."""
    s = [float(x) for x in table_speeds_rpm]
    pieces = [np.array([0.0])]
    if s[0] > 0:
        pieces.append(_refine(0.0, s[0], TABLE_SPACING_RPM)[1:])
    for a, b in zip(s, s[1:]):
        pieces.append(_refine(a, b, TABLE_SPACING_RPM)[1:])
    if s[-1] < MAX_SCENARIO_SPEED_RPM:
        pieces.append(_refine(s[-1], MAX_SCENARIO_SPEED_RPM, BEYOND_TABLE_SPACING_RPM)[1:])
    return np.unique(np.concatenate(pieces))


def friction_curve_speeds_rad_s(rig) -> np.ndarray:
    """The K spindle speeds [rad/s] at which the nut friction torque curve of ``rig`` is exchanged."""
    return friction_curve_speeds_rpm(rig.stribeck_table.speed_rpm) * RPM_TO_RAD_S


def torque_on_curve_Nm(curve_speeds_rad_s: np.ndarray, curve_torques_Nm: np.ndarray, spindle_speed_rad_s):
    """Nut friction torque M_rn [N m] at |speed| [rad/s] (float or array): linear between the curve
    speeds, held beyond the last one (as the measured table, ``StribeckTable.torque_Nm_at``)."""
    torque = np.interp(np.abs(spindle_speed_rad_s), curve_speeds_rad_s, curve_torques_Nm)
    return float(torque) if np.ndim(torque) == 0 else torque


@dataclass(frozen=True, eq=False)
class FrictionCurve:
    """A nut friction torque curve: torques [N m] at the rig's curve speeds [rad/s] (both (K,))."""

    speeds_rad_s: np.ndarray
    torques_Nm: np.ndarray

    def torque_Nm_at(self, spindle_speed_rad_s):
        """M_rn [N m] at |speed| [rad/s] (float or array), see :func:`torque_on_curve_Nm`."""
        return torque_on_curve_Nm(self.speeds_rad_s, self.torques_Nm, spindle_speed_rad_s)

    __call__ = torque_Nm_at
    """A curve is a torque function of |speed| too (for a model that takes any such function;
    ``ThermalModel.simulate`` also uses its speeds as the breakpoints of its quadrature)."""

    @classmethod
    def measured(cls, rig) -> "FrictionCurve":
        """The rig's measured Stribeck table sampled at its curve speeds (exactly the table)."""
        speeds = friction_curve_speeds_rad_s(rig)
        return cls(speeds, np.asarray(rig.stribeck_table.torque_Nm_at(speeds), dtype=float))
