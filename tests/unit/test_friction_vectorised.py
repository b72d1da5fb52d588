"""The friction models evaluated at all curve speeds in one call (thesis §2.3.2, ch. 5).

The vectorised curve must be the per-speed scalar evaluation, speed by speed: the scalar call has no
speed axis at all (floats out), so a broadcasting slip of the speed axis against the (n, 2) contact
axes shows up as a difference.
"""
import math

import numpy as np
import pytest
from ballscrew_mechanical import MechanicalModel, MechanicalOptions, friction, friction_scaling

FRICTION_MODELS = ["steinert", "olaru"]
PARAMETERS = ["literature", "adjusted"]


@pytest.fixture(scope="module")
def states(rig):
    """Contact states: preload only (all 168 balls loaded), 6 kN (test nut loaded, counter nut relieved)
    and 20 kN (the counter nut's balls lose contact: Q = 0 rows)."""
    m = MechanicalModel(rig, MechanicalOptions(friction_model="steinert"))
    results = {F: m.solve(None, F, 0.0) for F in (0.0, 6000.0, 20000.0)}
    assert not results[20000.0].balls.in_contact.all()   # the unloaded-ball branch is exercised
    return m, results


@pytest.mark.parametrize("load_N", [0.0, 6000.0, 20000.0])
@pytest.mark.parametrize("fp", PARAMETERS)
@pytest.mark.parametrize("fm", FRICTION_MODELS)
def test_curve_in_one_call_equals_the_scalar_loop(states, fm, fp, load_N):
    # Reference: the scalar function called once per curve speed (the loop MechanicalModel used
    # before), all 56 speeds; tolerance 1e-14 relative (the same arithmetic per element; only the
    # summation over the balls may be grouped differently, < 1e-15)
    m, results = states
    r = results[load_N]
    speeds = m.curve_speeds_rad_s
    assert len(speeds) == 56
    loop = [friction.nut_friction_torque(m, r.balls, float(w), r.element_temperatures_K, friction_model=fm,
                                         friction_parameters=fp, details=True) for w in speeds]
    torque, comps, diag = friction.nut_friction_torque(m, r.balls, speeds, r.element_temperatures_K,
                                                       friction_model=fm, friction_parameters=fp, details=True)
    assert all(isinstance(t, float) for t, _, _ in loop)
    assert torque.shape == (56,)
    np.testing.assert_allclose(torque, [t for t, _, _ in loop], rtol=1e-14, atol=0)
    for name in comps:
        np.testing.assert_allclose(comps[name], [c[name] for _, c, _ in loop], rtol=1e-14, atol=0, err_msg=name)
    for name in ("film_thickness_m", "film_density"):
        np.testing.assert_allclose(diag[name], np.stack([d[name] for _, _, d in loop]), rtol=1e-14, atol=0,
                                   err_msg=name)


@pytest.mark.slow
def test_solve_with_friction_scaling_uses_the_scalar_loop_curve(rig):
    # friction_scaling steinert (Fig. 10 / §5.3 scaling): curve = M_table * M_steinert(state) /
    # M_steinert(reference) at every speed; M_steinert(state) recomputed here speed by speed with the
    # scalar call; 1e-14 relative (plus two roundings of the ratio)
    m = MechanicalModel(rig, MechanicalOptions(friction_scaling="steinert"))
    r = m.solve(None, 6000.0, 100.0)
    scalar = [friction.nut_friction_torque(m, r.balls, float(w), r.element_temperatures_K,
                                           friction_model="steinert")[0] for w in m.curve_speeds_rad_s]
    reference = friction_scaling.reference_curve(m, m.assembly_temperature_K)
    np.testing.assert_allclose(r.nut_friction_curve_Nm * reference / m._measured_curve, scalar, rtol=1e-14, atol=0)


def test_drilling_moment_of_several_speeds_is_the_closed_form():
    # Eq. 23 without the shear cap, constant viscosity (alpha_p = 0: Roelands eta = eta_0) and a
    # circular contact a = b: M = 4 omega eta_0 / h int int r^2 dA over a quarter disc
    # = pi eta_0 omega a^4 / (2 h) (polynomial in rho: the Gauss-Legendre rule is exact; 1e-12)
    a = np.array([[0.2e-3, 0.3e-3], [0.25e-3, 0.1e-3]])
    p_max = np.full_like(a, 2e9)
    h = np.array([[0.1e-6, 0.2e-6], [0.3e-6, 0.05e-6]])
    omega = np.array([0.0, 3.0, 250.0])[:, None, None]          # speed axis in front of the contacts
    eta0 = 0.05
    M = friction.drilling_ehd_moment(a, a, p_max, np.broadcast_to(h, (3, 2, 2)), omega * np.ones((2, 2)),
                                     eta0=eta0, alpha_p=0.0, limiting_shear_coefficient=1e30)
    expected = math.pi * eta0 * omega * a ** 4 / (2 * h)
    assert M.shape == (3, 2, 2)
    np.testing.assert_allclose(M, expected, rtol=1e-12, atol=0)


def _direct_capped_drilling(a, b, p_max, h, omega_B, eta0, alpha_p, c_L):
    """Reference: the Eq. 23 integral with tau = min(eta(p) omega_B r / h, c_L p) evaluated point by
    point on a 12 x 12 Gauss-Legendre grid in elliptic polar coordinates (x = b rho cos phi,
    z = a rho sin phi, dA = a b rho d rho d phi), one contact at a time; also the fraction of capped points."""
    g, w = np.polynomial.legendre.leggauss(12)
    rho, wr = 0.5 * (g + 1), 0.5 * w
    phi, wp = 0.25 * np.pi * (g + 1), 0.25 * np.pi * w
    total, capped, points = 0.0, 0, 0
    for i, (ri, wi) in enumerate(zip(rho, wr)):
        for j, (pj, wj) in enumerate(zip(phi, wp)):
            r = math.hypot(b * ri * math.cos(pj), a * ri * math.sin(pj))
            p = p_max * math.sqrt(1 - ri ** 2)
            lg = math.log(eta0) + 9.67                                  # Roelands (1966)
            eta = eta0 * math.exp(lg * ((1 + p / 1.96e8) ** (alpha_p * 1.96e8 / lg) - 1))
            fluid = eta * omega_B * r / h
            capped += fluid > c_L * p
            points += 1
            total += min(fluid, c_L * p) * r * wi * wj * ri * a * b
    return 4 * total, capped / points


def test_drilling_moment_with_the_shear_cap_is_the_pointwise_minimum():
    # Eq. 23 with the limiting shear stress c_L p (Bair & Winer 1979): the one-sort evaluation for all
    # speeds against the integral of min(fluid, cap) point by point; speeds chosen so that none, part
    # and all of the contact is capped; 1e-13 relative (sums of 144 positive terms in another order)
    a = np.array([[0.9e-3, 0.8e-3], [0.5e-3, 0.7e-3]])
    b = np.array([[0.12e-3, 0.1e-3], [0.08e-3, 0.11e-3]])
    p_max = np.array([[2.0e9, 1.6e9], [1.2e9, 1.8e9]])
    h = np.array([[0.2e-6, 0.3e-6], [0.1e-6, 0.25e-6]])
    eta0, alpha_p, c_L = 0.08, 2e-8, 0.05
    omega = np.array([1e-6, 1e-3, 0.3, 30.0, 3e4])
    spin = omega[:, None, None] * np.ones((2, 2))
    M = friction.drilling_ehd_moment(a, b, p_max, np.broadcast_to(h, spin.shape), spin, eta0=eta0,
                                     alpha_p=alpha_p, limiting_shear_coefficient=c_L)
    fractions = []
    for k, w in enumerate(omega):
        for i in range(2):
            for j in range(2):
                ref, frac = _direct_capped_drilling(a[i, j], b[i, j], p_max[i, j], h[i, j], w, eta0, alpha_p, c_L)
                fractions.append(frac)
                assert M[k, i, j] == pytest.approx(ref, rel=1e-13)
    assert min(fractions) == 0.0 and max(fractions) == 1.0 and any(0 < f < 1 for f in fractions)


def test_drilling_moment_without_film_is_fully_capped():
    # h = 0 (standstill: no film, Eq. 3 with u = 0): the fluid shear is unbounded, the whole contact
    # carries c_L p: M = 4 int int c_L p r dA; must be finite (it is weighted by 1 - lambda = 0 in
    # Eq. 8, and 0 * nan would poison the torque); reference the pointwise integral above, 1e-13
    a, b, p_max = np.array([[0.4e-3, 0.3e-3]]), np.array([[0.1e-3, 0.2e-3]]), np.array([[1.5e9, 1.0e9]])
    M = friction.drilling_ehd_moment(a, b, p_max, np.zeros((1, 2)), np.zeros((1, 2)), eta0=0.05,
                                     alpha_p=2e-8, limiting_shear_coefficient=0.05)
    for j in range(2):
        ref, frac = _direct_capped_drilling(a[0, j], b[0, j], p_max[0, j], 1e-300, 1.0, 0.05, 2e-8, 0.05)
        assert frac == 1.0
        assert M[0, j] == pytest.approx(ref, rel=1e-13)
