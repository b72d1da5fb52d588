"""Hertzian point contact of a ball in a groove (thesis §2.2.2, Fig. 7; Harris & Kotzalas ch. 6).

All functions are vectorised over numpy arrays and use SI units. The ellipticity ``k = a / b`` is
solved exactly from the curvature difference with the complete elliptic integrals
(``scipy.special.ellipk`` / ``ellipe``, parameter m = 1 - 1/k^2); the Hamrock-Brewe approximation
(Hamrock & Brewe 1983, J. Lubr. Technol. 105) only gives the start value of that Newton iteration.

Notation (Harris): principal curvatures of body I (ball) and II (raceway) in the rolling plane (1)
and the transverse plane (2); curvature sum ``sum_rho`` and curvature difference ``F(rho)``; ``a`` is
the semi-axis across the rolling direction (along the groove), ``b`` the one along it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ellipe, ellipk


def reduced_compliance(youngs_modulus_1_Pa, poisson_1, youngs_modulus_2_Pa=None, poisson_2=None):
    """Elastic compliance of the pair, eta = (1 - nu1^2)/E1 + (1 - nu2^2)/E2 [1/Pa].

    The effective modulus of Hamrock-Dowson is E' = 2 / eta.
    """
    if youngs_modulus_2_Pa is None:
        youngs_modulus_2_Pa, poisson_2 = youngs_modulus_1_Pa, poisson_1
    return (1 - poisson_1 ** 2) / youngs_modulus_1_Pa + (1 - poisson_2 ** 2) / youngs_modulus_2_Pa


def groove_curvatures(ball_diameter_m, pitch_diameter_m, conformity, contact_angle_rad, inner,
                      helix_angle_rad=0.0):
    """Curvature sum and difference of a ball in the screw (inner) or nut (outer) groove.

    Parameters
    ----------
    ball_diameter_m
        Ball diameter D [m].
    pitch_diameter_m
        Ball-centre (pitch) diameter d_m [m].
    conformity
        Groove conformity f = r_groove / D [-].
    contact_angle_rad
        Loaded contact angle alpha [rad]; gamma = D cos(alpha) / d_m.
    inner
        True for the screw (convex in the rolling direction, like an inner ring), False for the nut.
    helix_angle_rad
        Lead angle lambda [rad]; the rolling-direction curvature of the groove along the helix is
        cos^2(lambda) times that of a ring (Meusnier); 0 for a bearing.

    Returns
    -------
    sum_rho, curvature_difference
        Sum_rho [1/m] and F(rho) [-] (Harris & Kotzalas Eq. 2.27-2.33).
    """
    D = ball_diameter_m
    gamma = D * np.cos(contact_angle_rad) / pitch_diameter_m
    c = np.cos(helix_angle_rad) ** 2
    if inner:
        rho_roll = (2.0 / D) * gamma / (1.0 - gamma) * c
    else:
        rho_roll = -(2.0 / D) * gamma / (1.0 + gamma) * c
    rho_ball = 2.0 / D
    rho_trans = -1.0 / (conformity * D)
    sum_rho = 2 * rho_ball + rho_roll + rho_trans
    diff = (rho_roll - rho_trans) / sum_rho
    return sum_rho, np.abs(diff)


def ellipticity_hamrock_brewe(curvature_difference):
    """Start value k ~ 1.0339 (R_y/R_x)^0.636 (Hamrock & Brewe 1983) from F(rho) [-].

    With R_y/R_x = (1 + F)/(1 - F) for the principal radii of the combined body.
    """
    F = np.clip(np.asarray(curvature_difference, float), 0.0, 1 - 1e-12)
    return np.maximum(1.0339 * ((1 + F) / (1 - F)) ** 0.636, 1.0)


def _curvature_difference_of_k(k):
    """F(rho) as a function of k: [(k^2+1)E - 2K] / [(k^2-1)E], its derivative dF/dk, K(m), E(m)
    and their derivatives dK/dk, dE/dk."""
    m = 1.0 - 1.0 / k ** 2
    K = ellipk(m)
    E = ellipe(m)
    num = (k ** 2 + 1) * E - 2 * K
    den = (k ** 2 - 1) * E
    # dK/dm, dE/dm (Abramowitz & Stegun 17.3.11/17.3.12), dm/dk = 2/k^3
    dE = (E - K) / (2 * m)
    dK = (E - (1 - m) * K) / (2 * m * (1 - m))
    dm = 2.0 / k ** 3
    dnum = 2 * k * E + ((k ** 2 + 1) * dE - 2 * dK) * dm
    dden = 2 * k * E + (k ** 2 - 1) * dE * dm
    return num / den, (dnum * den - num * dden) / den ** 2, K, E, dK * dm, dE * dm


FIRST_ORDER_STEP = 1e-7
"""|d ln k| of a Newton step below which the step is the last (:func:`ellipticity_exact`)."""


def ellipticity_exact(curvature_difference, tol=1e-12, max_iter=30, k_start=None):
    """Exact ellipticity k = a/b from F(rho) by Newton in ln k (Harris & Kotzalas Eq. 6.30).

    Newton converges quadratically: once every step |d ln k| is below ``FIRST_ORDER_STEP`` (1e-7)
    the stepped k is within ~1e-14 relative of the root, and K, E there follow from the last
    evaluation to first order in the step (error ~ step^2 ~ 1e-14), so a start value from the
    previous evaluation of nearly the same contacts (``k_start``) costs one evaluation of the
    elliptic integrals, not three.

    Parameters
    ----------
    curvature_difference
        F(rho) in [0, 1) [-].

    Returns
    -------
    k, K, E
        Ellipticity [-] and the complete elliptic integrals of the first and second kind at
        m = 1 - 1/k^2.
    """
    F = np.atleast_1d(np.asarray(curvature_difference, float))
    k = ellipticity_hamrock_brewe(F) if k_start is None else np.array(k_start, float)
    small = F < 1e-9
    k = np.where(small, 1.0 + 1e-3, k)
    for _ in range(max_iter):
        Fk, dF, K, E, dK, dE = _curvature_difference_of_k(k)
        # Newton in x = ln k keeps k > 1
        dx = (Fk - F) / (dF * k)
        dx = np.clip(dx, -0.5, 0.5)
        k_new = np.where(small, k, k * np.exp(-dx))
        if not np.any(small) and np.all(np.abs(dx) < FIRST_ORDER_STEP):
            dk = k_new - k
            return k_new, K + dK * dk, E + dE * dk
        k = k_new
        if np.all(np.abs(dx[~small]) < tol):
            break
    k = np.where(small, 1.0, k)
    m = 1.0 - 1.0 / k ** 2
    return k, ellipk(m), ellipe(m)


@dataclass(frozen=True)
class ContactGeometry:
    """Load-independent Hertz coefficients of one or many contacts (arrays)."""

    sum_rho_1_m: np.ndarray
    ellipticity: np.ndarray
    K: np.ndarray
    E: np.ndarray
    compliance_1_Pa: float

    @property
    def stiffness_N_m1_5(self) -> np.ndarray:
        """Hertz constant K_c with Q = K_c delta^(3/2) [N/m^1.5]."""
        return approach_per_force_2_3(self) ** -1.5


def contact_geometry(sum_rho_1_m, curvature_difference, compliance_1_Pa, k_start=None) -> ContactGeometry:
    """Solve the ellipse shape for given curvatures (exact elliptic integrals).

    ``k_start`` (e.g. the previous Newton iterate's k) replaces the Hamrock-Brewe start value.
    """
    k, K, E = ellipticity_exact(curvature_difference, k_start=k_start)
    return ContactGeometry(np.atleast_1d(np.asarray(sum_rho_1_m, float)), k, K, E, compliance_1_Pa)


def approach_per_force_2_3(g: ContactGeometry):
    """delta / Q^(2/3) [m / N^(2/3)]: delta = delta* (3 Q eta / (2 sum_rho))^(2/3) sum_rho / 2."""
    k, K, E = g.ellipticity, g.K, g.E
    delta_star = (2 * K / np.pi) * (np.pi / (2 * k ** 2 * E)) ** (1 / 3)
    return delta_star * (1.5 * g.compliance_1_Pa / g.sum_rho_1_m) ** (2 / 3) * g.sum_rho_1_m / 2


def contact_ellipse(g: ContactGeometry, normal_force_N):
    """Semi-axes, maximum pressure and approach of the Hertz contact (Harris & Kotzalas Eq. 6.39-6.45).

    Parameters
    ----------
    g
        Contact geometry.
    normal_force_N
        Normal force Q [N] (>= 0; zero gives zeros).

    Returns
    -------
    a_m, b_m, p_max_Pa, approach_m
        a = a* (3 Q eta / (2 sum_rho))^(1/3) across the rolling direction, b likewise with
        b* = (2E/(pi k))^(1/3), p_max = 3Q / (2 pi a b), approach delta [m].
    """
    Q = np.maximum(np.asarray(normal_force_N, float), 0.0)
    k, E = g.ellipticity, g.E
    base = (1.5 * Q * g.compliance_1_Pa / g.sum_rho_1_m) ** (1 / 3)
    a = (2 * k ** 2 * E / np.pi) ** (1 / 3) * base
    b = (2 * E / (np.pi * k)) ** (1 / 3) * base
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(Q > 0, 1.5 * Q / (np.pi * a * b), 0.0)
    delta = approach_per_force_2_3(g) * Q ** (2 / 3)
    return a, b, p, delta


def combined_stiffness(k_screw, k_nut):
    """Series Hertz constant of the two contacts of a ball, K = (K_s^(-2/3) + K_n^(-2/3))^(-3/2).

    Both contacts carry the same normal force Q (ball equilibrium without inertia), so the
    approaches add: delta = (Q/K_s)^(2/3) + (Q/K_n)^(2/3) [N/m^1.5].
    """
    return (k_screw ** (-2 / 3) + k_nut ** (-2 / 3)) ** -1.5
