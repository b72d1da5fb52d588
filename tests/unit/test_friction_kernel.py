"""The compiled Steinert friction (ballscrew_mechanical.friction_kernel) against independent references.

- the drilling moment (Eq. 23 with the limiting shear stress) against scipy's adaptive quadrature
  over the contact ellipse in Cartesian coordinates;
- the whole curve (56 speeds, every contact of a solved state) against a direct numpy evaluation
  of the thesis equations per contact and speed (the powers of U, U G / W, L and Lambda taken
  element by element, the drilling moment as the pointwise min(fluid, capped) on the 12 x 12 grid),
  which is how the model was evaluated before it was compiled.
(That friction_kernel.py is in the compiled-kernel cache's content key is checked with the other
compiled files of the package in test_ball_kernel.py.)
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from ballscrew_mechanical import (
    MechanicalModel,
    MechanicalOptions,
    friction,
    friction_kernel,
)
from scipy import integrate


def _quad_drilling(a, b, p_max, h, omega_B, eta0, alpha_p, c_L):
    """4 int_0^b int_0^{a sqrt(1 - (x/b)^2)} min(eta(p) omega_B r / h, c_L p) r dz dx, r = sqrt(x^2 + z^2),
    p = p_max sqrt(1 - (x/b)^2 - (z/a)^2), Roelands eta (Roelands 1966; constants 9.67, 1.96e8 Pa)."""
    lg = math.log(eta0) + 9.67

    def tau_r(z, x):
        p = p_max * math.sqrt(max(1 - (x / b) ** 2 - (z / a) ** 2, 0.0))
        eta = eta0 * math.exp(lg * ((1 + p / 1.96e8) ** (alpha_p * 1.96e8 / lg) - 1))
        r = math.hypot(x, z)
        return min(eta * omega_B * r / h, c_L * p) * r

    value, _err = integrate.dblquad(tau_r, 0.0, b, 0.0, lambda x: a * math.sqrt(max(1 - (x / b) ** 2, 0.0)),
                                    epsabs=0.0, epsrel=1e-9)
    return 4 * value


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")   # quadpack at the cap's kink
@pytest.mark.parametrize(("omega_B", "rel"), [(1e-3, 1e-7), (0.1, 1e-7), (1.0, 1.5e-2), (30.0, 1.5e-2), (3e3, 1.5e-2)])
def test_compiled_drilling_moment_is_the_integral_of_eq_23_with_the_cap(omega_B, rel):
    # One elliptic contact of a ball screw (a/b = 6, 1.5 GPa) at drilling speeds from all fluid to
    # mostly capped. Reference: scipy dblquad over the quarter ellipse in x, z (relative accuracy
    # 1e-9 asked). Tolerances: without the cap (omega_B <= 0.1 here) the integrand is smooth in the
    # elliptic polar coordinates and the 12 x 12 Gauss-Legendre rule agrees to 6e-9 (1e-7 asked); with
    # part of the contact capped min() has a kink inside the ellipse, which the 12 x 12 rule does not
    # resolve: 0.4-0.85 % measured at 0.3-30 rad/s (the model's quadrature error, not the sort's:
    # test_friction_vectorised.py checks the sort against the pointwise minimum on the same grid to
    # 1e-13), 1.5e-2 asked.
    a, b, p_max, h = 0.9e-3, 0.15e-3, 1.5e9, 0.2e-6
    eta0, alpha_p, c_L = 0.08, 2e-8, 0.05
    M = friction.drilling_ehd_moment(np.array([a]), np.array([b]), np.array([p_max]), np.array([h]),
                                     np.array([omega_B]), eta0=eta0, alpha_p=alpha_p, limiting_shear_coefficient=c_L)
    assert M[0] == pytest.approx(_quad_drilling(a, b, p_max, h, omega_B, eta0, alpha_p, c_L), rel=rel)


def _direct_drilling(a, b, p_max, s, eta0, alpha_p, c_L):
    """Eq. 23 with the cap on the 12 x 12 grid of the model, point by point: 4 a b sum
    min(eta s r, c_L p) r w (s = omega_B / h, (K, n, 2); inf without film)."""
    rho, W = friction_kernel.DRILL_RHO, friction_kernel.DRILL_W
    phi = 0.25 * np.pi * (np.polynomial.legendre.leggauss(12)[0] + 1)
    p = p_max[..., None] * np.sqrt(1 - rho ** 2)                                           # (n, 2, 12)
    lg = math.log(eta0) + 9.67
    eta = eta0 * np.exp(lg * ((1 + p / 1.96e8) ** (alpha_p * 1.96e8 / lg) - 1))
    q = np.sqrt((b[..., None] * np.cos(phi)) ** 2 + (a[..., None] * np.sin(phi)) ** 2)    # (n, 2, 12)
    r = rho[:, None] * q[..., None, :]                                                    # (n, 2, 12, 12)
    cap = c_L * p[..., :, None] * np.ones_like(r)
    with np.errstate(invalid="ignore"):   # s = inf (no film): all capped, also where r = 0 (unloaded)
        tau = np.where(np.isinf(s)[..., None, None], cap, np.minimum(eta[..., :, None] * r * s[..., None, None], cap))
    return 4 * a * b * np.sum(tau * r * W, axis=(-2, -1))


def _direct_steinert(m, ch, speeds, T):
    """Steinert's torque and parts at ``speeds`` (K,) by the thesis equations element by element."""
    rig, th = m.rig, m.rig.spindle.thread
    lub, par = rig.lubricant, rig.friction.steinert
    D, dm, E = th.ball_diameter_m, th.nominal_diameter_m, m.E / (1 - m.nu ** 2)
    Q, a, b, p = ch.normal_force_N, ch.semi_axis_a_m, ch.semi_axis_b_m, ch.max_pressure_Pa
    Rx, _ = friction.rolling_radii(D, dm, (th.groove_conformity, rig.nuts.test_nut.groove_conformity),
                                   ch.contact_angle_rad, th.helix_angle_rad)
    u, roll, spin = friction.kinematics(D, dm, ch.contact_angle_rad, speeds)            # u (K, n)
    eta0 = friction.lubricant_dynamic_viscosity(lub, T)
    U, W, G = friction.hamrock_dowson_groups(eta0, u[..., None], Rx, Q, E, lub.pressure_viscosity_coefficient_1_Pa)
    L = eta0 * lub.temperature_viscosity_coefficient_1_K * u ** 2 / lub.thermal_conductivity_W_mK
    phi_T = (3.94 / (3.94 + L ** 0.62))[..., None]                                        # Eq. 4, 19
    loaded = Q > 0   # unloaded balls (Q = 0, a = b = 0): Hertz ellipticity, no Coulomb or EHD force
    ab = np.where(loaded, a / np.where(loaded, b, 1.0), ch.ellipticity)
    h = phi_T * 4.3 * U ** 0.68 * W ** -0.073 * G ** 0.49 * (1 - np.exp(-1.28 * ab)) * Rx   # Eq. 3, 4
    rq = math.hypot(par.roughness_ball_um, par.roughness_groove_um) * 1e-6
    Lam = h / rq                                                                          # Eq. 5
    lam = np.where(Lam <= 0, 1.0, np.where(Lam > friction.lubricant_film_factor(rq), 0.0,
                                           np.exp(-par.B * Lam ** par.C)))               # Eq. 6, 7, 9
    d = friction.pure_rolling_distance(a, D)
    with np.errstate(invalid="ignore", divide="ignore"):
        F_c = np.where(loaded, np.abs(2 / 3 * np.pi * par.slide_friction * b * p / a ** 2
                                      * (d ** 3 - 3 * d * a ** 2 + a ** 3)), 0.0)                 # Eq. 16
    F_ehd = np.where(loaded, phi_T * 8.6 * (U * G / W) ** 0.8 / G * Q, 0.0)                # Eq. 18, 19
    M_coulomb = 3 * np.pi / 16 * par.coulomb_friction * Q * a                             # Eq. 22
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(h > 0, spin * speeds[:, None, None] / h, np.inf)
    M_ehd = _direct_drilling(a, b, p, s, eta0, lub.pressure_viscosity_coefficient_1_Pa,
                             m.options.limiting_shear_stress_coefficient)                 # Eq. 23
    parts = {"hysteresis": 3 / 16 * par.damping_constant * b * Q * roll[:, None] + 0 * lam,   # Eq. 13-15
             "rolling": (lam * F_c + (1 - lam) * F_ehd) * D / 2 * roll[:, None],          # Eq. 8, 20
             "drilling": (lam * M_coulomb + (1 - lam) * M_ehd) * spin}                    # Eq. 24, 25
    return {name: x.sum(axis=(-2, -1)) for name, x in parts.items()}, lam, h


@pytest.mark.parametrize("load_N", [0.0, 6000.0, 20000.0])
def test_compiled_curve_is_the_direct_evaluation_of_the_equations(rig, load_N):
    # Every contact of a solved state (168 balls; preload only, 6 kN, 20 kN: the counter nut's balls
    # unloaded), the rig's 56 curve speeds
    # (0 included: no film, all capped). The compiled kernel takes the powers of the speed apart
    # (U^0.68 = U_1^0.68 |omega|^0.68, ...), sums in another order and sorts the drilling points;
    # each costs a few units in the last place: 1e-12 relative asked (observed 2e-14).
    m = MechanicalModel(rig, MechanicalOptions(friction_model="steinert"))
    r = m.solve(None, load_N, 0.0)
    T = float(np.mean(r.element_temperatures_K["nut"]))
    speeds = m.curve_speeds_rad_s
    direct, lam, h = _direct_steinert(m, r.balls, speeds, T)
    torque, comps, diag = friction.nut_friction_torque(m, r.balls, speeds, r.element_temperatures_K, details=True)
    assert 0 < np.mean((lam > 0) & (lam < 1)) < 1   # the mixed regime is exercised, and not only it
    for name in ("hysteresis", "rolling", "drilling"):
        np.testing.assert_allclose(comps[name], direct[name], rtol=1e-12, atol=0, err_msg=name)
    np.testing.assert_allclose(torque, sum(direct.values()), rtol=1e-12, atol=0)
    np.testing.assert_allclose(diag["mixing_factor"], lam, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(diag["film_thickness_m"], h, rtol=1e-12, atol=0)
