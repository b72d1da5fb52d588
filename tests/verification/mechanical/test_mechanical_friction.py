"""Friction trends of thesis chapter 5 (Figs. 34-39) and the Stribeck table."""
import numpy as np
import pytest
from ballscrew_rig.units import RPM_TO_RAD_S

from ballscrew_mechanical import MechanicalModel, MechanicalOptions
from ballscrew_mechanical import friction

RPM = RPM_TO_RAD_S


@pytest.fixture(scope="module")
def states(rig):
    m = MechanicalModel(rig, MechanicalOptions(friction_model="steinert"))
    return m, m.solve(None, 0.0), m.solve(None, 6000.0)


def _torque(model, res, rpm, fm, fp="literature"):
    return friction.nut_friction_torque(model, res.balls, rpm * RPM, res.element_temperatures_K,
                                        friction_model=fm, friction_parameters=fp, details=True)


@pytest.mark.parametrize("fm", ["steinert", "olaru"])
def test_low_speed_tends_to_the_coulomb_limit(states, fm):
    # §5.1, Figs. 35, 38b: at low speed no film forms, solid-body (Coulomb) friction alone remains:
    # the torque at 0.01 rpm is the standstill (pure Coulomb) torque within 0.5 %, and the fluid parts vanish
    m, r0, _ = states
    t_slow, comps, _ = _torque(m, r0, 0.01, fm)
    t_zero, _, _ = _torque(m, r0, 0.0, fm)
    assert t_slow == pytest.approx(t_zero, rel=0.005)
    if fm == "steinert":
        assert comps["rolling_ehd"] + comps["drilling_ehd"] < 0.005 * t_slow
    else:
        assert comps["hydrodynamic_rolling"] < 0.005 * t_slow


def test_steinert_mixing_factor_falls_with_speed(states):
    # §5.1, Fig. 35: lambda (share of solid-body friction, Eq. 9) is 1 at standstill and falls as the
    # speed (film) grows: strictly decreasing mean over 1 .. 2000 rpm, below 0.5 at 2000 rpm
    m, r0, _ = states
    lam = [np.mean(_torque(m, r0, n, "steinert")[2]["mixing_factor"]) for n in (0, 1, 10, 100, 500, 1000, 2000)]
    assert lam[0] == pytest.approx(1.0)
    assert all(b < a for a, b in zip(lam[1:], lam[2:]))
    assert lam[-1] < 0.5


def test_olaru_friction_coefficient_falls_with_speed(states):
    # §5.2, Fig. 38b: mu_m (Eq. 10) is mu_0 at standstill and falls with speed, bounded below by mu_min
    m, r0, _ = states
    mu = [np.mean(_torque(m, r0, n, "olaru")[2]["friction_coefficient"]) for n in (0, 10, 100, 1000, 2000)]
    assert mu[0] == pytest.approx(0.2)
    assert all(b <= a for a, b in zip(mu, mu[1:])) and mu[-1] < mu[0]
    assert min(mu) >= 0.01 - 1e-12


@pytest.mark.parametrize("fm", ["steinert", "olaru"])
@pytest.mark.parametrize("rpm", [10, 500, 1000])
def test_friction_with_6_kN_exceeds_friction_without(states, fm, rpm):
    # §5.1, Fig. 34: with an external load the normal forces grow and so does the friction
    m, r0, r6 = states
    assert _torque(m, r6, rpm, fm)[0] > _torque(m, r0, rpm, fm)[0]


def test_adjusted_parameters_move_the_low_speed_friction_as_in_the_thesis(states):
    # §5.1: slide / Coulomb friction 0.1 -> 0.13 raises Steinert's low-speed friction;
    # §5.2: mu_0 0.2 -> 0.1 lowers Olaru's
    m, r0, _ = states
    assert _torque(m, r0, 10, "steinert", "adjusted")[0] > _torque(m, r0, 10, "steinert", "literature")[0]
    assert _torque(m, r0, 10, "olaru", "adjusted")[0] < _torque(m, r0, 10, "olaru", "literature")[0]


def test_stribeck_table_is_linear_in_abs_speed_and_held_at_the_ends(rig):
    table = rig.stribeck_table
    s, t = table.speed_rpm, table.torque_Nm
    mid = 0.5 * (s[1] + s[2])
    assert table.torque_Nm_at(-mid * RPM) == pytest.approx(0.5 * (t[1] + t[2]), rel=1e-12)
    assert table.torque_Nm_at(10 * s[-1] * RPM) == pytest.approx(t[-1], rel=1e-12)
    m = MechanicalModel(rig, MechanicalOptions(friction_model="stribeck_table"))
    r = m.solve(None, 0.0, 500 * RPM)
    assert r.nut_friction_torque_Nm == pytest.approx(np.interp(500, s, t), rel=1e-12)


def test_pure_rolling_distance_is_heathcote_for_small_contacts():
    # Eq. 17 for a << D: d^3 - 3 d a^2 + a^3 = 0, d = 0.347 a (Heathcote); 0.5 % for a/D = 0.01
    d = friction.pure_rolling_distance(np.array([0.06e-3]), 6e-3)
    assert d[0] / 0.06e-3 == pytest.approx(0.3473, rel=0.005)
