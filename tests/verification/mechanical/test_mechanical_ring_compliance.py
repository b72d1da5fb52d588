"""Thick-ring (Lame) radial compliance of nut and screw in series with each ball."""
import math

import numpy as np
import pytest

from ballscrew_mechanical import MechanicalModel, MechanicalOptions
from ballscrew_mechanical.balls import evaluate_balls, helical_ball_set
from ballscrew_mechanical.hertz import reduced_compliance


def _nut_balls(rig, ring_m_N):
    th, nut = rig.spindle.thread, rig.nuts.test_nut
    z = -nut.turns * th.lead_m / 2 + (np.arange(nut.balls) + 0.5) * th.lead_m / nut.balls_per_turn
    bs = helical_ball_set(z, 2 * np.pi * z / th.lead_m, 1.0, ball_diameter_m=th.ball_diameter_m,
                          pitch_diameter_m=th.nominal_diameter_m, conformity_screw=th.groove_conformity,
                          conformity_nut=nut.groove_conformity, contact_angle_deg=nut.contact_angle_deg,
                          helix_angle_rad=th.helix_angle_rad,
                          compliance_1_Pa=reduced_compliance(rig.steel.youngs_modulus_Pa, rig.steel.poisson_ratio))
    bs.ring_compliance_m_N = ring_m_N
    return bs


@pytest.mark.parametrize("axial_shift_m", [2e-6, 5e-6])
def test_ring_give_is_lames_thick_cylinder_under_the_balls_pressure(rig, axial_shift_m):
    """Every ball of the test nut pushed by the same axial groove shift (equal loads). Hand Lame
    (Timoshenko & Goodier §33): the nut, a thick cylinder a = d_m/2 + D/2 cos(alpha0) .. b = outer
    radius under the internal pressure p_n = Z Q_r / (2 pi a L), widens by u_n = p_n a / E ((b^2 +
    a^2)/(b^2 - a^2) + nu); the solid screw (radius c = d_m/2 - D/2 cos(alpha0)) under p_s = Z Q_r /
    (2 pi c L) shrinks by u_s = p_s c (1 - nu)/E; Q_r = Q e.e_r the ball's radial load, L = turns x
    lead. The model's radial give of each ball equals u_n + u_s, and its Hertz approach is what is
    left of the interference, |A0 n0 + Delta - (u_n + u_s) e_r| - A0 = (Q/K)^(2/3). Tolerance 1e-6
    relative (the per-ball solve converges to 1e-13)."""
    model = MechanicalModel(rig, MechanicalOptions())
    nut, th = rig.nuts.test_nut, rig.spindle.thread
    bs = _nut_balls(rig, model.ring_compliance_m_N(nut))
    lam = th.helix_angle_rad
    delta = np.tile([0.0, 0.0, axial_shift_m], (bs.n, 1))
    st = evaluate_balls(bs, delta)
    E, nu = rig.steel.youngs_modulus_Pa, rig.steel.poisson_ratio
    h = 0.5 * th.ball_diameter_m * math.cos(math.radians(nut.contact_angle_deg))
    a, b, c = 0.5 * th.nominal_diameter_m + h, 0.5 * nut.outer_diameter_m, 0.5 * th.nominal_diameter_m - h
    L = nut.turns * th.lead_m
    Q_r = st.normal_force_N * np.einsum("ij,ij->i", st.direction, bs.radial_dir)
    p_n, p_s = nut.balls * Q_r / (2 * math.pi * a * L), nut.balls * Q_r / (2 * math.pi * c * L)
    u = p_n * a / E * ((b * b + a * a) / (b * b - a * a) + nu) + p_s * c * (1 - nu) / E
    np.testing.assert_allclose(st.ring_deflection_m, u, rtol=1e-6)
    # the relative shift's part along the helix does not load a ball (normal plane: cos(lambda))
    A = bs.centre_distance0_m * bs.normal0 + axial_shift_m * math.cos(lam) * bs.axial_dir - u[:, None] * bs.radial_dir
    *_, K = bs.contact_constants(st.contact_angle_rad)
    np.testing.assert_allclose(np.linalg.norm(A, axis=1) - bs.centre_distance0_m,
                               (st.normal_force_N / K) ** (2 / 3), rtol=1e-6)
    # the rings give a few per cent of the approach (in series: softer than the rigid ring)
    rigid = evaluate_balls(_nut_balls(rig, 0.0), delta)
    assert 0.9 < st.normal_force_N.mean() / rigid.normal_force_N.mean() < 1.0


def test_ring_tangent_is_the_derivative_of_the_ball_forces(rig):
    """The Sherman-Morrison tangent of the series ring + Hertz spring against central finite
    differences of Q e (step 1e-10 m on a ~3e-6 m approach: error ~1e-4 relative)."""
    model = MechanicalModel(rig, MechanicalOptions())
    bs = _nut_balls(rig, model.ring_compliance_m_N(rig.nuts.test_nut))
    rng = np.random.default_rng(1)
    delta = np.tile([0.0, 0.0, 4e-6], (bs.n, 1)) + 3e-7 * rng.standard_normal((bs.n, 3))
    st = evaluate_balls(bs, delta)
    h = 1e-10
    for j in range(3):
        dp, dm = delta.copy(), delta.copy()
        dp[:, j] += h
        dm[:, j] -= h
        fd = (evaluate_balls(bs, dp).force_on_ball_pair - evaluate_balls(bs, dm).force_on_ball_pair) / (2 * h)
        # the K(alpha) change is left out of the tangent (documented): 1e-2 relative of the largest entry
        np.testing.assert_allclose(st.tangent[:, :, j], fd, atol=1e-2 * np.abs(fd).max())
