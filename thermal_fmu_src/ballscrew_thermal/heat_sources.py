"""Heat sources of the test rig (thesis §2.4.1, §4.2; Eq. 47/48 with the catalogue's d_M^3).

Every function returns SI values: torques in N m, heat flows in W.
"""
from __future__ import annotations

import numpy as np

from ballscrew_rig import UserInputError
from ballscrew_rig.units import RAD_S_TO_RPM

PALMGREN_BRANCH_NU_N = 2000.0
"""nu * n [mm^2/s * 1/min] where the two branches of Eq. 47/48 meet."""


def palmgren_speed_torque_Nm(f0: float, viscosity_mm2_s: float, speed_rpm: float, mean_diameter_mm: float) -> float:
    """Speed-dependent friction torque M_0 of a rolling bearing (Palmgren; thesis Eq. 47/48 corrected).

    M_0 = 1e-7 f_0 (nu n)^(2/3) d_M^3  [N mm]  for nu n >= 2000,
    M_0 = 160e-7 f_0 d_M^3             [N mm]  for nu n <  2000
    (the thesis prints d_M^2, an erratum; the bearing catalogue's Palmgren formula has d_M^3).

    Parameters
    ----------
    f0
        Bearing factor f_0 for the speed-dependent torque [-].
    viscosity_mm2_s
        Kinematic viscosity nu of the lubricant at operating temperature [mm^2/s].
    speed_rpm
        Speed n [1/min] (its magnitude is used).
    mean_diameter_mm
        Mean bearing diameter d_M [mm].

    Returns
    -------
    float or numpy.ndarray
        M_0 of one bearing [N m] (an array if ``speed_rpm`` is one).
    """
    nu_n = viscosity_mm2_s * np.abs(speed_rpm)
    m0_Nmm = np.where(nu_n >= PALMGREN_BRANCH_NU_N, 1e-7 * f0 * nu_n ** (2.0 / 3.0), 160e-7 * f0) \
        * mean_diameter_mm ** 3
    return m0_Nmm * 1e-3 if np.ndim(m0_Nmm) else float(m0_Nmm) * 1e-3


def loose_bearing_branch_speed_rad_s(rig) -> float:
    """|omega| [rad/s] at which the loose bearings' Palmgren torque changes branch (Eq. 47/48):
    nu n = :data:`PALMGREN_BRANCH_NU_N`. Below it the heat is linear in |omega|, above it
    proportional to |omega|^(5/3); the torque jumps by about 1 % there."""
    b = rig.bearings.loose
    return PALMGREN_BRANCH_NU_N / b.grease_base_oil_viscosity_mm2_s / RAD_S_TO_RPM


def loose_bearing_heat_W(rig, params, speed_rad_s: float) -> float:
    """Heat of the loose bearings, Q = M_rs |omega| * looseBearingFactor (thesis Eq. 35, 46-48, §4.2.1).

    M_rs = M_0 (the load term M_1 is neglected as in §4.2.1) per bearing, times the bearing count;
    the thesis' halving in Eq. 35 is not applied: all of it goes into the bearing dummy (§4.2.1).
    Zero at standstill. Vectorised over ``speed_rad_s``.
    """
    return loose_bearing_heat_per_factor_W(rig, speed_rad_s) * params.loose_bearing_factor


def loose_bearing_heat_per_factor_W(rig, speed_rad_s: float) -> float:
    """:func:`loose_bearing_heat_W` at looseBearingFactor 1, M_rs |omega| [W] (the factor is applied
    last, so a caller that keeps this and multiplies gets the same bits)."""
    w = np.abs(speed_rad_s)
    b = rig.bearings.loose
    n_rpm = w * RAD_S_TO_RPM
    m0 = palmgren_speed_torque_Nm(b.f0, b.grease_base_oil_viscosity_mm2_s, n_rpm, b.mean_diameter_mm)
    return m0 * b.count * w


def fixed_bearing_heat_W(rig, params, speed_rad_s: float) -> float:
    """Heat of the fixed bearing pair, Q = M_r,ref |omega| * fixBearingFactor (thesis Eq. 34, §4.2.1).

    The reference torque of the rig file is the torque of the pair as the thesis used it (one
    ZKLF3080-2RS-PE value); no halving (all heat into the dummy). Vectorised over ``speed_rad_s``.
    """
    return fixed_bearing_heat_per_factor_W(rig, speed_rad_s) * params.fix_bearing_factor


def fixed_bearing_heat_per_factor_W(rig, speed_rad_s: float) -> float:
    """:func:`fixed_bearing_heat_W` at fixBearingFactor 1, M_r,ref |omega| [W] (factor applied last)."""
    return rig.bearings.fixed.reference_torque_Nm * np.abs(speed_rad_s)


def nut_screw_heat_W(nut_friction_torque_Nm: float, speed_rad_s: float, nut_screw_factor: float) -> float:
    """Heat of the nut-screw interface, Q_ns = M_rn |omega| * nutScrewFactor (thesis Eq. 33, §4.2.2) [W].

    Vectorised over the torque and the speed.

    Raises
    ------
    UserInputError
        A negative or non-finite friction torque.
    """
    torque = np.asarray(nut_friction_torque_Nm, dtype=float)
    if not (np.all(np.isfinite(torque)) and np.all(torque >= 0)):
        raise UserInputError(f"nut_friction_torque_Nm = {nut_friction_torque_Nm!r}; allowed: a finite number >= 0")
    q = torque * np.abs(speed_rad_s) * nut_screw_factor
    return q if np.ndim(q) else float(q)
