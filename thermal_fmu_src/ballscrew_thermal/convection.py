"""Convection coefficients of the free surfaces and the air gaps, compiled (thesis §2.4.2.2, §4.1,
Table 1; VDI-Waermeatlas): the one implementation of every correlation, called by the time loop, the
system's reference coefficients and the implicit reference run.

Air data at the film temperature T_f = (T_s + T_inf) / 2 (:func:`film_air`), beta = 1 / T_f (ideal
gas, thesis Eq. 41); a moving surface takes max(moving case, still case), formed by the caller;
radiation is neglected (thesis §2.4.2). The functions are compiled with ``cache=True`` and take the
air table and a scratch vector ``air`` of 4, so that nothing is allocated per call.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import compile_cache  # noqa: F401 - registers the per-user cache locator before the decorators run
from .air import TABLE_T_MAX_K, TABLE_T_MIN_K, air_property_rows

GRAVITY_M_S2 = 9.80665
"""Standard gravity g [m/s^2] (thesis Eq. 41)."""
MIN_TEMPERATURE_DIFFERENCE_K = 1e-3
"""|T_s - T_inf| used when the surface is at ambient temperature (free convection needs a Delta T)."""
CRITICAL_RAYLEIGH_HORIZONTAL_LAYER = 1708.0
"""Onset of convection in a horizontal fluid layer heated from below (Rayleigh-Benard)."""
LAMINAR_REYNOLDS_LIMIT = 5e5
"""Re_L of the laminar-turbulent transition on a flat plate."""

CASE_CODES = {"horizontal_cylinder": 0, "horizontal_cylinder_inside": 0, "vertical_plane": 1,
              "inclined_plane": 1, "horizontal_plane_up": 2, "horizontal_plane_down": 3,
              "rotating_cylinder": 4, "moving_cylinder": 5, "moving_plane_lengthwise": 5}
"""Code of every Table 1 case of a free surface (``ballscrew_rig.rig.ConvectionCase`` except
``horizontal_gap``, which is :func:`h_gap`); codes >= :data:`FIRST_FORCED_CODE` are forced."""
FIRST_FORCED_CODE = 4
FORCED_EXPONENT = {"rotating_cylinder": 2.0 / 3.0, "moving_cylinder": 0.5, "moving_plane_lengthwise": 0.5}
"""h of a forced case is proportional to speed**exponent at a fixed film temperature (Becker:
Re^(2/3); laminar flat plate: Re^(1/2)); the time loop scales h at unit speed by it."""


@njit(cache=True, nogil=True)
def film_air(film_K, table, air) -> None:
    """air = (k [W/(m K)], nu [m^2/s], Pr [-], a [m^2/s]) at the film temperature [K], linear in the
    1 K table ``table`` (rows from :data:`ballscrew_thermal.air.TABLE_T_MIN_K`).

    Raises
    ------
    ValueError
        Film temperature outside the table (230 K .. 450 K).
    """
    if not (TABLE_T_MIN_K <= film_K <= TABLE_T_MAX_K):
        raise ValueError("film temperature outside the air table 230 K .. 450 K")
    x = film_K - TABLE_T_MIN_K
    i = min(int(x), table.shape[0] - 2)
    f = x - i
    for j in range(4):
        a, b = table[i, j], table[i + 1, j]
        air[j] = a + f * (b - a)


@njit(cache=True, nogil=True)
def nu_rotating_cylinder_becker(re, pr) -> float:
    """Becker (1963), cylinder rotating in still air: Nu_D = 0.133 Re^(2/3) Pr^(1/3), with
    Re = omega D^2 / nu (thesis Eq. 38 with S_sur = omega D / 2, d_0 = D as Becker defines it);
    valid for Re < 4.3e5, 0.7 < Pr < 670. The forced part only."""
    return 0.133 * re ** (2.0 / 3.0) * pr ** (1.0 / 3.0)


@njit(cache=True, nogil=True)
def nu_flat_plate(re, pr) -> float:
    """Plane (or cylinder) moved lengthwise, mean Nu_L over the length L: laminar (Re_L < 5e5,
    Pohlhausen) 0.664 Re^(1/2) Pr^(1/3); turbulent (Incropera Eq. 7.38, mixed boundary layer)
    (0.037 Re^0.8 - 871) Pr^(1/3)."""
    pr3 = pr ** (1.0 / 3.0)
    return 0.664 * math.sqrt(re) * pr3 if re < LAMINAR_REYNOLDS_LIMIT else (0.037 * re ** 0.8 - 871.0) * pr3


@njit(cache=True, nogil=True)
def nu_horizontal_cylinder_churchill_chu(ra, pr) -> float:
    """Churchill and Chu (1975), free convection from a horizontal cylinder (thesis Eq. 40):
    Nu_D = (0.6 + 0.387 Ra^(1/6) / (1 + (0.559/Pr)^(9/16))^(8/27))^2."""
    return (0.6 + 0.387 * ra ** (1 / 6.) / (1. + (0.559 / pr) ** (9 / 16.)) ** (8 / 27.)) ** 2.0


@njit(cache=True, nogil=True)
def nu_vertical_plane_churchill(ra, pr) -> float:
    """Churchill and Chu (1975), free convection at a vertical plane of height H:
    Nu_H = (0.825 + 0.387 Ra^(1/6) (1 + (0.492/Pr)^(9/16))^(-8/27))^2."""
    term = (0.825 + (0.387 * ra ** (1 / 6.) * (1.0 + (pr / 0.492) ** (-0.5625)) ** (-8.0 / 27.0)))
    return term * term


@njit(cache=True, nogil=True)
def nu_horizontal_plane_vdi(ra, pr, buoyancy_assisted) -> float:
    """VDI-Waermeatlas, free convection at a horizontal plate of characteristic length A / P.
    Buoyancy-assisted (hot facing up, cold facing down): Nu = 0.766 (Ra f2)^(1/5) for Ra f2 < 7e4,
    else 0.15 (Ra f2)^(1/3), f2 = (1 + (0.322/Pr)^(11/20))^(20/11); opposed: Nu = 0.6 (Ra f1)^(1/5),
    f1 = (1 + (0.492/Pr)^(9/16))^(-16/9)."""
    if buoyancy_assisted:
        f2 = (1.0 + (0.322 / pr) ** 0.55) ** (20.0 / 11.0)
        return 0.766 * (ra * f2) ** 0.2 if ra * f2 < 7e4 else 0.15 * (ra * f2) ** (1.0 / 3.0)
    f1 = (1.0 + (0.492 / pr) ** (9.0 / 16.0)) ** (-16.0 / 9.0)
    return 0.6 * (ra * f1) ** 0.2


@njit(cache=True, nogil=True)
def nu_horizontal_layer(ra) -> float:
    """Horizontal air layer heated from below (thesis §4.1): below the critical Rayleigh number
    1708 the air does not move, Nu = 1 (conduction, Gobin and Perot 1999); above it Hollands et al.
    (1975): Nu = 1 + 1.44 [1 - 1708/Ra]^+ + [(Ra/5830)^(1/3) - 1]^+."""
    if ra < CRITICAL_RAYLEIGH_HORIZONTAL_LAYER:
        return 1.0
    return 1.0 + 1.44 * (1.0 - CRITICAL_RAYLEIGH_HORIZONTAL_LAYER / ra) + max((ra / 5830.0) ** (1 / 3) - 1.0, 0.0)


@njit(cache=True, nogil=True)
def h_case(code, length, speed, ts, amb, table, air) -> float:
    """Heat transfer coefficient h = Nu k / L [W/(m^2 K)] of one Table 1 case (thesis Eq. 42).

    Parameters
    ----------
    code
        :data:`CASE_CODES` of the case.
    length
        Characteristic length L [m]: diameter (cylinders), height (vertical plane), A/P (horizontal
        plane), length along the motion (moving plane / cylinder).
    speed
        omega [rad/s] for the rotating cylinder (Re = omega L^2 / nu), surface speed [m/s] for the
        moving cases (Re = v L / nu); ignored by free convection.
    ts, amb
        Surface and ambient temperature [K].
    table, air
        Air table (:func:`ballscrew_thermal.air.air_property_rows`) and a scratch vector of 4.
    """
    film = 0.5 * (ts + amb)
    film_air(film, table, air)
    k, nu, pr = air[0], air[1], air[2]
    if code == 4:
        return nu_rotating_cylinder_becker(abs(speed) * length ** 2.0 / nu, pr) * k / length
    if code == 5:
        return nu_flat_plate(abs(speed) * length / nu, pr) * k / length
    dt = max(abs(ts - amb), MIN_TEMPERATURE_DIFFERENCE_K)
    gr = GRAVITY_M_S2 * (1.0 / film) * dt * length ** 3.0 / nu ** 2.0      # Grashof, thesis Eq. 41
    ra = pr * gr
    if code == 0:
        nus = nu_horizontal_cylinder_churchill_chu(ra, pr)
    elif code == 1:
        nus = nu_vertical_plane_churchill(ra, pr)
    else:
        nus = nu_horizontal_plane_vdi(ra, pr, (ts >= amb) == (code == 2))
    return nus * k / length


@njit(cache=True, nogil=True)
def h_gap(gap, hot, cold, table, air) -> float:
    """Heat transfer coefficient h = Nu k / delta [W/(m^2 K)] across a horizontal air gap of width
    ``gap`` = delta [m] between surfaces at ``hot`` and ``cold`` [K] (Table 1 'Static Horizontal
    Gap', :func:`nu_horizontal_layer`), Ra_delta = g beta dT delta^3 / (nu a)."""
    film_air(0.5 * (hot + cold), table, air)
    k, nu, al = air[0], air[1], air[3]
    dt = max(abs(hot - cold), MIN_TEMPERATURE_DIFFERENCE_K)
    ra = GRAVITY_M_S2 * (1.0 / (0.5 * (hot + cold))) * dt * gap ** 3.0 / (nu * al)
    return nu_horizontal_layer(ra) * k / gap


def heat_transfer_coefficient(case: str, length_m: float, speed: float, surface_K: float, ambient_K: float) -> float:
    """:func:`h_case` of the case named ``case`` (``ballscrew_rig.rig.ConvectionCase``) [W/(m^2 K)],
    called from Python (construction, reference run, tests)."""
    return h_case(CASE_CODES[case], float(length_m), float(speed), float(surface_K), float(ambient_K),
                  air_property_rows(), np.empty(4))


def h_horizontal_gap(gap_m: float, hot_K: float, cold_K: float) -> float:
    """:func:`h_gap` called from Python [W/(m^2 K)]."""
    return h_gap(float(gap_m), float(hot_K), float(cold_K), air_property_rows(), np.empty(4))
