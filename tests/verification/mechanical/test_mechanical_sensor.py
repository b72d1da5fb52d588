"""The displacement sensor's reading (rig section displacement_sensor, issue 11 item 3) against hand
calculations. The WZL LVDT: holder clamped at the support nut (which rides on the spindle and follows
the spindle point under its centre), tip on the test nut's motor-side face."""
import math

import pytest

from ballscrew_mechanical import MechanicalModel, MechanicalOptions


@pytest.fixture(scope="module")
def model(rig):
    return MechanicalModel(rig, MechanicalOptions())


def test_the_shipped_rig_reads_with_the_support_nut_lvdt(rig):
    s = rig.displacement_sensor
    assert s.mount == "support_nut" and s.holder_material in rig.materials
    for key in ("holder_length_m", "touch_point_z_m"):
        assert rig.sources[f"displacement_sensor.{key}"].strip()


def test_uniform_warming_reads_only_a_mismatch_of_the_holder(rig, model):
    """Everything dT = 5 K above the initial (= assembly) temperature, no load: with the radial
    expansion the rig grows homogeneously about the fixed bearing, so the test nut and the spindle
    point under the support nut move apart by alpha dT (z_touch - z_support) = alpha dT x 0.120 m.
    A holder of the same steel at the same temperature grows by alpha dT L_h with L_h = 0.120 m:
    the reading is zero (1e-9 m: Newton's force criterion over the contact stiffness); a holder
    left at the initial temperature reads -alpha dT (z_touch - z_support) (hand, 1e-3 relative).
    The MTPlus displacement is zero in both cases."""
    T0 = rig.assembly_temperature_K
    dT = 5.0
    temps = {k: T0 + dT for k in model.bodies}
    warm_holder = model.solve_element_temperatures(temps, sensor_holder_temperature_K=T0 + dT)
    cold_holder = model.solve_element_temperatures(temps, sensor_holder_temperature_K=T0)
    a = rig.steel.thermal_expansion_1_K
    gap = rig.displacement_sensor.touch_point_z_m - rig.nuts.support_nut.center_offset_m
    assert abs(warm_holder.sensor_displacement_m) < 1e-9
    assert cold_holder.sensor_displacement_m == pytest.approx(-a * dT * gap, rel=1e-3)
    assert abs(warm_holder.displacement_m) < 1e-9
    # the holder's own growth alone: alpha_h (T_h - T_initial) L_h (exact: the model adds it)
    assert warm_holder.sensor_displacement_m - cold_holder.sensor_displacement_m == pytest.approx(
        a * dT * rig.displacement_sensor.holder_length_m, rel=1e-9)


@pytest.mark.parametrize("load_N", [2000.0, 6000.0])
def test_under_load_the_sensor_adds_the_spindle_between_support_and_test_nut(rig, model, load_N):
    """Cold, axial load F on the test nut: sensor - MTPlus displacement = the spindle's shortening
    between the support nut's centre and the test nut's centre minus the test nut's own shortening
    between its touch point and its centre (bars, ball load F1 = F + F2 spread uniformly over the
    ball zone -l/2..l/2, F2 the spacer force, l = turns x lead; the spindle between the support nut
    and the ball zone carries F):
    s - d = [F (z_c - z_s) - (F1 - P) l/8] / EA_spindle - (F1 - P) l/8 / EA_nut, P the preload
    (subtracts the reference). Tolerance 2 % (equal ball loads assumed; bending of the flanged nut)."""
    r = model.solve(None, load_N)
    th, nut = rig.spindle.thread, rig.nuts.test_nut
    E = rig.steel.youngs_modulus_Pa
    EA_s = E * math.pi / 4 * th.root_diameter_m ** 2
    EA_n = E * math.pi / 4 * (nut.outer_diameter_m ** 2 - nut.inner_diameter_m ** 2)
    length = -rig.nuts.support_nut.center_offset_m
    l = nut.turns * th.lead_m
    extra = r.preload_force_N + load_N - rig.preload.force_N
    hand = (load_N * length - extra * l / 8) / EA_s - extra * l / 8 / EA_n
    assert r.sensor_displacement_m - r.displacement_m == pytest.approx(hand, rel=0.02)
    assert r.sensor_displacement_m > r.displacement_m > 0


def test_the_mtplus_mount_reports_the_mtplus_quantity(rig):
    mtplus = rig.model_copy(update={"displacement_sensor": rig.displacement_sensor.model_copy(
        update={"mount": "spindle_under_nut"})})
    r = MechanicalModel(mtplus, MechanicalOptions()).solve(None, 3000.0, sensor_holder_temperature_K=320.0)
    assert r.sensor_displacement_m == r.displacement_m
