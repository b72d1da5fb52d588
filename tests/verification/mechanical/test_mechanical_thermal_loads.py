"""Thermal loads (Thermic Load Substitutes, thesis Eq. 56, 57) in the full model."""
import numpy as np
import pytest

from ballscrew_mechanical import MechanicalModel, MechanicalOptions


@pytest.fixture(scope="module")
def model(rig):
    return MechanicalModel(rig, MechanicalOptions())


def _uniform(model, T):
    return {name: T for name in model.bodies}


@pytest.mark.parametrize("radial, tol", [(True, 1e-8), (False, 1e-4)])
def test_uniformly_heated_spindle_lengthens_freely_without_force(rig, radial, tol):
    # test_rig.md: a free spindle heated uniformly by dT lengthens by alpha dT L and carries no force.
    # Everything (spindle, nuts, spacer) heated by 10 K. With radial_thermal_expansion the whole
    # geometry grows similarly: length change alpha dT L (1e-8 rel, force criterion 1e-6 N), preload and ball forces unchanged
    # (1e-5: second order in the preload deflection), nut displacement < 1 nm. Axial-only thermal loads (MTPlus default) leave the offset of
    # the screw and nut curvature centres (about 0.25 mm along z) out of the expansion: 1e-4 relative.
    model = MechanicalModel(rig, MechanicalOptions(radial_thermal_expansion=radial, force_tolerance_N=1e-6))
    cold = model.solve_element_temperatures(_uniform(model, 293.15))
    dT = 10.0
    warm = model.solve_element_temperatures(_uniform(model, 293.15 + dT))
    # (the cold state already stretches the spindle between the nuts by the preload: subtract it)
    uz = warm.spindle_displacement_m[:, 2] - cold.spindle_displacement_m[:, 2]
    L = rig.spindle.length_m
    assert uz[-1] - uz[0] == pytest.approx(rig.steel.thermal_expansion_1_K * dT * L, rel=tol)
    assert warm.preload_force_N == pytest.approx(cold.preload_force_N, rel=max(1e-5, 100 * tol))
    np.testing.assert_allclose(warm.balls.normal_force_N, cold.balls.normal_force_N, rtol=max(1e-5, 100 * tol),
                               atol=1e-6)
    assert abs(warm.displacement_m) < (1e-9 if radial else 2e-8)


@pytest.mark.slow
def test_incremental_and_at_once_thermal_loads_give_the_same_equilibrium(rig):
    # §6.4.3: UH applies the temperature change in increments; the model is elastic, so 1 and 7
    # increments reach the same equilibrium (force criterion 1e-6 N: displacement within 1e-12 m)
    T = {"spindle": 293.15 + np.linspace(0, 3, 312)[:1] * 0 + 1.5, "nut": 296.0, "counternut": 295.5}
    results = []
    for n in (1, 7):
        m = MechanicalModel(rig, MechanicalOptions(thermal_increments=n, force_tolerance_N=1e-6))
        zc = m.bodies["spindle"].element_centre_m
        T["spindle"] = 293.15 + 2.0 * zc / zc.max()
        results.append(m.solve_element_temperatures(T, axial_load_N=3000.0))
    a, b = results
    assert a.displacement_m == pytest.approx(b.displacement_m, abs=1e-12)
    assert a.preload_force_N == pytest.approx(b.preload_force_N, abs=1e-5)
    np.testing.assert_allclose(a.balls.normal_force_N, b.balls.normal_force_N, atol=1e-5)


def test_warmer_nut_raises_and_warmer_spindle_lowers_the_contact_pressure(model):
    # thesis §6.5, Fig. 50: spindle 2 K warmer -> lower contact pressure, nut 2 K warmer -> higher
    base = model.solve_element_temperatures(_uniform(model, 293.15))
    spindle = model.solve_element_temperatures({"spindle": 295.15, "nut": 293.15, "counternut": 293.15})
    nuts = model.solve_element_temperatures({"spindle": 293.15, "nut": 295.15, "counternut": 295.15})
    p0 = base.balls.max_pressure_Pa[:, 0].mean()
    assert spindle.balls.max_pressure_Pa[:, 0].mean() < p0
    assert nuts.balls.max_pressure_Pa[:, 0].mean() > p0
    assert spindle.preload_force_N < base.preload_force_N < nuts.preload_force_N
    # warm nut system expands relative to the spindle: the test nut moves towards the motor (> 0)
    assert nuts.displacement_m > 0
