"""Radial (hoop) compliance of nut and screw under the balls' radial loads (thick ring, Lame; thesis §2.3.1).

Each ball sees a linear radial spring in series with its Hertz contact: Lame's ring under the mean
pressure of equal ball loads, the local (Winkler) approximation for unequal ones.
"""
from __future__ import annotations

import math


def nut_ring_factor(inner_radius_m: float, outer_radius_m: float, poisson_ratio: float) -> float:
    """f_nut = E u(a) / (p a) = (b^2 + a^2)/(b^2 - a^2) + nu of a thick ring under internal pressure [-]."""
    a2, b2 = inner_radius_m ** 2, outer_radius_m ** 2
    return (b2 + a2) / (b2 - a2) + poisson_ratio


def screw_ring_factor(outer_radius_m: float, bore_radius_m: float, poisson_ratio: float) -> float:
    """f_screw = -E u(c) / (p c) = (c^2 + c_i^2)/(c^2 - c_i^2) - nu under external pressure [-] (1 - nu solid)."""
    c2, ci2 = outer_radius_m ** 2, bore_radius_m ** 2
    return (c2 + ci2) / (c2 - ci2) - poisson_ratio


def ball_radial_compliance(*, balls: int, loaded_length_m: float, youngs_modulus_Pa: float, poisson_ratio: float,
                           nut_contact_radius_m: float, nut_outer_radius_m: float, screw_contact_radius_m: float,
                           screw_bore_radius_m: float = 0.0) -> float:
    """Radial compliance c_r [m/N] of nut and screw rings behind one ball.

    Both bodies are long thick-walled cylinders under a uniform pressure over the loaded length
    (plane stress, Lame; Timoshenko & Goodier, Theory of Elasticity, §33; Roark's Formulas for Stress
    and Strain, Table 13.5 cases 1a, 1c): nut (inner radius a, outer radius b, internal pressure p)
    u(a) = p a / E ((b^2 + a^2)/(b^2 - a^2) + nu); screw (outer radius c, bore radius c_i, external
    pressure p) u(c) = -p c / E ((c^2 + c_i^2)/(c^2 - c_i^2) - nu), for a solid screw
    u(c) = -p c (1 - nu) / E. A ball's radial load Q_r = Q cos(alpha) is spread over its share of the
    loaded surface, 2 pi r L / Z, so p = Q_r Z / (2 pi r L), the radius cancels and
    c_r = Z / (2 pi L E) (f_nut + f_screw).

    Parameters
    ----------
    balls
        Z, balls of the nut over the loaded length.
    loaded_length_m
        L, axial length the balls occupy (turns x lead) [m].
    nut_contact_radius_m, nut_outer_radius_m
        a, b: radius of the ball-nut contact, outer radius of the nut body [m].
    screw_contact_radius_m, screw_bore_radius_m
        c, c_i: radius of the ball-screw contact, bore of a hollow screw (0: solid) [m].
    """
    if not 0.0 <= screw_bore_radius_m < screw_contact_radius_m < nut_contact_radius_m < nut_outer_radius_m:
        raise ValueError("ring compliance: allowed radii 0 <= screw bore < screw contact < nut contact < nut outer")
    f = nut_ring_factor(nut_contact_radius_m, nut_outer_radius_m, poisson_ratio) \
        + screw_ring_factor(screw_contact_radius_m, screw_bore_radius_m, poisson_ratio)
    return balls * f / (2.0 * math.pi * loaded_length_m * youngs_modulus_Pa)
