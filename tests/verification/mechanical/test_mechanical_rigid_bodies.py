"""Rigid-body oracles: a single nut under axial load, and the lift-off of a spacer-preloaded double nut."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from ballscrew_mechanical import MechanicalModel, MechanicalOptions
from ballscrew_mechanical.balls import helical_ball_set
from ballscrew_mechanical.hertz import reduced_compliance
from ballscrew_mechanical.rigid_ring import solve_rigid_ring


def _test_nut_balls(rig):
    th, nut = rig.spindle.thread, rig.nuts.test_nut
    z = -nut.turns * th.lead_m / 2 + (np.arange(nut.balls) + 0.5) * th.lead_m / nut.balls_per_turn
    return helical_ball_set(z, 2 * np.pi * z / th.lead_m, 1.0, ball_diameter_m=th.ball_diameter_m,
                            pitch_diameter_m=th.nominal_diameter_m, conformity_screw=th.groove_conformity,
                            conformity_nut=nut.groove_conformity, contact_angle_deg=nut.contact_angle_deg,
                            helix_angle_rad=th.helix_angle_rad,
                            compliance_1_Pa=reduced_compliance(rig.steel.youngs_modulus_Pa, rig.steel.poisson_ratio))


def _closed_form_force(bs, delta_a):
    """Axial force of Z identical balls for an axial groove shift delta_a (exact Jones geometry).

    The part delta_a sin(lambda) of the shift along the helix moves the curvature centres along
    their own locus (the groove) and does not load the ball: the ball sees delta_a cos(lambda)
    along the axial direction e_a of the groove's normal plane."""
    A0 = bs.centre_distance0_m
    A = A0 * bs.normal0[0] + delta_a * bs.axial_dir[0] @ np.array([0.0, 0.0, 1.0]) * bs.axial_dir[0]
    L = np.linalg.norm(A)
    alpha = math.atan2(abs(A @ bs.axial_dir[0]), A @ bs.radial_dir[0])
    *_, K = bs.contact_constants(np.array([alpha]))
    return bs.n * K[0] * max(L - A0, 0.0) ** 1.5 * A[2] / L


@pytest.mark.parametrize("load_N, textbook_tol", [(1000.0, 0.02), (5000.0, 0.04)])
def test_single_rigid_nut_loads_every_ball_equally_and_matches_closed_form(rig, load_N, textbook_tol):
    bs = _test_nut_balls(rig)
    # the rigid screw moves axially against the rigid nut (only u_z free)
    q, st = solve_rigid_ring(bs, [0, 0, load_N, 0, 0, 0], free_dofs=(2,))
    # every ball equal (1e-9 relative: symmetry of the helix about the axis)
    assert np.ptp(st.normal_force_N) < 1e-9 * st.normal_force_N.mean()
    # closed form: Fa(delta_a) = Z K(alpha) delta^1.5 e_z.e (Jones geometry); displacement to 1e-8
    delta_a = brentq(lambda d: _closed_form_force(bs, d) - load_N, 1e-9, 1e-4, xtol=1e-16)
    assert q[2] == pytest.approx(delta_a, rel=1e-8)
    # axial stiffness: model's dF/du by finite difference vs the closed form's; and the textbook
    # small-deflection formula k_a = 1.5 (Z K)^(2/3) Fa^(1/3) s^(5/3), s = sin(alpha0) cos(lambda),
    # within 2 % at 1 kN and 4 % at 5 kN (it freezes the contact angle, which grows with load)
    dF = 1e-3 * load_N
    q2, _ = solve_rigid_ring(bs, [0, 0, load_N + dF, 0, 0, 0], free_dofs=(2,))
    k_model = dF / (q2[2] - q[2])
    k_closed = (_closed_form_force(bs, delta_a + 1e-10) - _closed_form_force(bs, delta_a - 1e-10)) / 2e-10
    assert k_model == pytest.approx(k_closed, rel=1e-3)  # finite-difference step error < 0.1 %
    *_, K0 = bs.contact_constants(np.array([math.radians(45.0)]))
    s = math.sin(math.radians(45.0)) * math.cos(rig.spindle.thread.helix_angle_rad)
    k_text = 1.5 * (bs.n * K0[0]) ** (2 / 3) * load_N ** (1 / 3) * s ** (5 / 3)
    assert k_model == pytest.approx(k_text, rel=textbook_tol)


def test_double_nut_lift_off_at_2_to_the_1_5_preload(rig):
    # test_rig.md: two identical preloaded nuts, Hertz exponent 3/2, rigid bodies and rings: the unloaded nut
    # lifts off at 2^(3/2) = 2.83 x preload. The oracle has a rigid spacer: the rig's 1e10 N/m spring
    # would add P/k to the lift-off travel (+6 %), so the spacer is made 1000 x stiffer here. Our
    # contacts also change angle with load (Jones geometry), which moves the lift-off a little above
    # 2^(3/2): the same closed form with the exact geometry, Fa(2 delta_a0) / Fa(delta_a0) with
    # Fa(delta_a0) = P, is met within 0.2 %, and 2^(3/2) within 2 %.
    stiff = rig.model_copy(update={"preload": rig.preload.model_copy(update={"spacer_stiffness_N_m": 1e13})})
    model = MechanicalModel(stiff, MechanicalOptions(body_model="rigid_axial", load_steps=4, ring_compliance=False))
    P = rig.preload.force_N
    res0 = model.solve(None, 0.0)
    assert res0.preload_force_N == pytest.approx(P, rel=1e-9)
    counter = res0.balls.nut_index == 1

    def counter_nut_force(F):
        r = model.solve(None, F)
        return r.balls.normal_force_N[counter, 0].sum()

    F_lift = brentq(lambda F: counter_nut_force(F) - 1e-6, 2.0 * P, 3.5 * P, xtol=1.0)
    bs = _test_nut_balls(rig)
    d0 = brentq(lambda d: _closed_form_force(bs, d) - P, 1e-9, 1e-4, xtol=1e-16)
    exact_ratio = _closed_form_force(bs, 2 * d0) / P
    assert F_lift / P == pytest.approx(exact_ratio, rel=0.002)
    assert F_lift / P == pytest.approx(2 ** 1.5, rel=0.02)
    # beyond lift-off the counter nut carries nothing, the test nut carries the whole load
    r = model.solve(None, 1.1 * F_lift)
    assert np.all(r.balls.normal_force_N[counter] == 0.0)
    # rigid nuts moving only axially: every ball of a nut equal
    t = r.balls.normal_force_N[~counter, 0]
    assert np.ptp(t) < 1e-6 * t.mean()
