"""The nut friction torque curve: the measured Stribeck curve scaled by a friction
model's load dependence, at the rig's curve speeds."""
import numpy as np
import pytest

from ballscrew_mechanical import MechanicalModel, MechanicalOptions
from ballscrew_rig.friction_curve import FrictionCurve, friction_curve_speeds_rad_s, torque_on_curve_Nm


def test_unscaled_curve_is_the_measured_table_and_the_torque_is_read_from_it(rig):
    m = MechanicalModel(rig, MechanicalOptions())
    r = m.solve(None, 4000.0, 60.0)
    measured = FrictionCurve.measured(rig)
    assert r.nut_friction_curve_Nm.shape == friction_curve_speeds_rad_s(rig).shape
    np.testing.assert_array_equal(r.nut_friction_curve_Nm, measured.torques_Nm)
    assert r.nut_friction_torque_Nm == pytest.approx(rig.stribeck_table.torque_Nm_at(60.0), rel=1e-12)


@pytest.mark.parametrize("scaling", ["steinert", "olaru"])
def test_scaling_ratio_is_one_at_the_reference_state(rig, scaling):
    """Reference = no external load, cold preload at the initial temperature: the scaled curve is
    the measured one there (1e-11 relative: the same contact state solved twice, each to the
    equilibrium's round-off floor, equilibrium.POLISH_FLOOR_N = 3e-9 N; measured up to 1.1e-12 at
    T0 + 5 K, where the cold solve stops at 2.9e-9 N)."""
    for T0 in (rig.assembly_temperature_K, rig.assembly_temperature_K + 5.0):
        m = MechanicalModel(rig, MechanicalOptions(friction_scaling=scaling))
        r = m.solve(None, 0.0, 0.0, initial_temperature_K=T0)
        np.testing.assert_allclose(r.nut_friction_curve_Nm, FrictionCurve.measured(rig).torques_Nm, rtol=1e-11)


def test_steinert_scaling_follows_the_boundary_regime_load_law(rig):
    """At standstill Steinert's torque is in the boundary regime (no film: lambda = 1, Eq. 7-9): the
    hysteresis M_A = 3/16 c b Q (Eq. 13) and the Coulomb drilling 3 pi/16 mu Q a (Eq. 22) grow as
    Q^(4/3), the Coulomb rolling force (Eq. 16, b p a) as Q, since the Hertz semi-axes a, b and p_max
    grow as Q^(1/3) (§2.2.2). So the scaling ratio at omega = 0 is, by hand from the state's ball
    normal forces and the reference's three components,
    [(M_A + M_C)_ref sum Q^(4/3) / sum Q_ref^(4/3) + M_B,ref sum Q / sum Q_ref] / M_ref.
    Tolerance 2 % (the contact angles and with them the transmission ratios change with the load,
    which the hand law leaves out). The curve at a loaded state is the measured table times it."""
    steinert = MechanicalModel(rig, MechanicalOptions(friction_model="steinert"))
    ref = steinert.solve(None, 0.0, 0.0)
    comps = ref.friction_components
    scaled = MechanicalModel(rig, MechanicalOptions(friction_scaling="steinert"))
    for load in (3000.0, 6000.0):
        r = scaled.solve(None, load, 0.0)
        Q, Q0 = r.balls.normal_force_N[:, 0], ref.balls.normal_force_N[:, 0]
        s43 = np.sum(Q ** (4 / 3)) / np.sum(Q0 ** (4 / 3))
        s1 = np.sum(Q) / np.sum(Q0)
        hand = ((comps["hysteresis"] + comps["drilling"]) * s43 + comps["rolling"] * s1) \
            / (comps["hysteresis"] + comps["drilling"] + comps["rolling"])
        measured = FrictionCurve.measured(rig).torques_Nm
        assert r.nut_friction_curve_Nm[0] / measured[0] == pytest.approx(hand, rel=0.02)
        assert hand > 1.2  # the loaded test nut's balls outweigh the unloaded counter nut's
        # the torque at the speed input is the scaled curve there
        speeds = friction_curve_speeds_rad_s(rig)
        assert r.nut_friction_torque_Nm == torque_on_curve_Nm(speeds, r.nut_friction_curve_Nm, 0.0)

