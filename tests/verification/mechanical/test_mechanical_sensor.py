"""What the displacement sensor reads (rig section displacement_sensor) against hand calculations:
the spindle's wind-up from the motor coupling, the thread-riding displacement free of it, and a
sensor on a support nut that rides the thread (thesis §3.1-3.2, §6.5)."""
import math

import numpy as np
import pytest

from ballscrew_mechanical import MechanicalModel, MechanicalOptions
from ballscrew_mechanical.beams import RZ


@pytest.fixture(scope="module")
def model(rig):
    return MechanicalModel(rig, MechanicalOptions())


@pytest.fixture(scope="module")
def support_rig(rig):
    return rig.model_copy(update={"displacement_sensor": rig.displacement_sensor.model_copy(
        update={"mount": "support_nut"})})


@pytest.fixture(scope="module")
def support_model(support_rig):
    return MechanicalModel(support_rig, MechanicalOptions())


def torsionally_rigid_spindle(rig, options: MechanicalOptions) -> MechanicalModel:
    """The same model with every spindle rotation about the axis held: no wind-up (held before
    the first solve, which condenses the structure)."""
    model = MechanicalModel(rig, options)
    spindle = model.structure.spindle
    model.structure.free[spindle.dof(np.arange(spindle.n_nodes), RZ)] = False
    return model


def torsion_flexibility_rad_per_Nm(rig, z_m: float) -> float:
    """int_0^z dz / (G J(z)) of the spindle [rad / (N m)], J = pi d^4 / 32 per section (the thread
    at its root diameter, as the beam model), G = E / (2 (1 + nu))."""
    steel = rig.steel
    G = steel.youngs_modulus_Pa / (2 * (1 + steel.poisson_ratio))
    total = 0.0
    for s in rig.spindle.sections:
        d = rig.spindle.thread.root_diameter_m if s.name == "thread" else s.outer_diameter_m
        length = max(0.0, min(z_m, s.z_end_m) - s.z_start_m)
        total += length / (G * math.pi * d ** 4 / 32)
    return total


def test_the_shipped_rig_reads_the_thread_next_to_the_test_nut(rig):
    """The default is what the thesis compares with the LVDT (§6.5) and test_rig.md says to read the
    cold test as: the test nut relative to the thread next to it."""
    assert rig.displacement_sensor.mount == "thread_at_test_nut"
    for key in ("holder_length_m", "touch_point_z_m"):
        assert rig.sources[f"displacement_sensor.{key}"].strip()


@pytest.mark.parametrize("z_m", [0.65, 0.9, 1.15])
def test_the_windup_is_the_hand_formula(rig, model, z_m):
    """Spindle held in torsion at the motor coupling only, nuts held against rotation: the contacts
    carry the helix torque F P / 2 pi, so the thread at the nut turns by that torque times
    int dz / GJ from the coupling to the nut and moves the nut axially by P / 2 pi per rad:
    wind-up = F (P / 2 pi)^2 int_0^z dz / GJ (hand). Tolerance 3 %: the ball loads spread the torque
    over the nut length (+/- 20 mm about its centre) and the counter nut's preload torque changes
    a little under load."""
    load = 4000.0
    r = model.solve(None, load, 0.0, z_m)
    p = rig.spindle.thread.lead_m / (2 * math.pi)
    hand = load * p ** 2 * torsion_flexibility_rad_per_Nm(rig, z_m)
    assert r.spindle_windup_m == pytest.approx(hand, rel=0.03)
    assert hand > 0.2e-6  # a quarter of the cold compliance at 0.9 m: the assertion can fail


def test_the_thread_riding_displacement_has_no_windup(rig, model):
    """With a torsionally rigid spindle there is no wind-up, and the thread-riding displacement of
    the real (flexible) spindle equals it, although the wind-up is 30 % of it. Tolerance 1 %: the
    spindle also twists within the nut, where the balls hand the torque over, which shifts the balls
    against each other by F (P/2pi)^2 (l/2) / GJ ~ 0.005 um/kN (0.25 % measured)."""
    rigid = torsionally_rigid_spindle(rig, MechanicalOptions())
    for load in (2000.0, 6000.0):
        flexible, stiff = model.solve(None, load, 0.0, 0.9), rigid.solve(None, load, 0.0, 0.9)
        assert abs(stiff.spindle_windup_m) < 1e-12
        assert flexible.displacement_m == pytest.approx(stiff.displacement_m, rel=1e-2)
        assert flexible.spindle_windup_m > 0.1 * flexible.displacement_m


@pytest.mark.parametrize("load_N", [2000.0, 6000.0])
def test_a_support_nut_on_the_thread_adds_the_spindle_between_the_nuts(rig, support_model, load_N):
    """Cold, axial load F on the test nut, sensor on a support nut riding the thread at z_s, tip on
    the test nut's motor-side face: sensor - displacement = the spindle's axial shortening between
    support nut and test-nut centre minus the test nut's own shortening between its touch point and
    its centre (bars, ball load F1 = F + F2 spread uniformly over the ball zone, F2 the spacer force,
    l = turns x lead; P the preload) plus the twist between the two nuts (the full helix torque
    F P / 2 pi over z_c - z_s):
    [F (z_c - z_s) - (F1 - P) l/8] / EA_s - (F1 - P) l/8 / EA_n + F (P/2pi)^2 (z_c - z_s) / GJ.
    Tolerance 2 % (equal ball loads assumed; bending of the flanged nut)."""
    r = support_model.solve(None, load_N)
    th, nut = rig.spindle.thread, rig.nuts.test_nut
    E = rig.steel.youngs_modulus_Pa
    G = E / (2 * (1 + rig.steel.poisson_ratio))
    EA_s = E * math.pi / 4 * th.root_diameter_m ** 2
    EA_n = E * math.pi / 4 * (nut.outer_diameter_m ** 2 - nut.inner_diameter_m ** 2)
    GJ_s = G * math.pi * th.root_diameter_m ** 4 / 32
    length = -rig.nuts.support_nut.center_offset_m
    l = nut.turns * th.lead_m
    extra = r.preload_force_N + load_N - rig.preload.force_N
    axial = (load_N * length - extra * l / 8) / EA_s - extra * l / 8 / EA_n
    twist = load_N * (th.lead_m / (2 * math.pi)) ** 2 * length / GJ_s
    assert r.sensor_displacement_m - r.displacement_m == pytest.approx(axial + twist, rel=0.02)
    # the twist is larger than the tolerance: without it the assertion above fails
    assert twist > 0.02 * (axial + twist)


def test_uniform_warming_reads_only_a_mismatch_of_the_holder(rig, support_model):
    """Everything dT = 5 K above the initial (= assembly) temperature, no load: with the radial
    expansion the rig grows homogeneously about the fixed bearing, so the test nut and the thread
    under the support nut move apart by alpha dT (z_touch - z_support) = alpha dT x 0.120 m. A
    holder of the same steel at the same temperature grows by alpha dT L_h with L_h = 0.120 m: the
    reading is zero (1e-9 m: Newton's force criterion over the contact stiffness); a holder left at
    the initial temperature reads -alpha dT (z_touch - z_support) (hand, 1e-3 relative). The
    displacement relative to the thread is zero in both cases."""
    T0 = rig.assembly_temperature_K
    dT = 5.0
    temps = {k: T0 + dT for k in support_model.bodies}
    warm_holder = support_model.solve_element_temperatures(temps, sensor_holder_temperature_K=T0 + dT)
    cold_holder = support_model.solve_element_temperatures(temps, sensor_holder_temperature_K=T0)
    a = rig.steel.thermal_expansion_1_K
    gap = rig.displacement_sensor.touch_point_z_m - rig.nuts.support_nut.center_offset_m
    assert abs(warm_holder.sensor_displacement_m) < 1e-9
    assert cold_holder.sensor_displacement_m == pytest.approx(-a * dT * gap, rel=1e-3)
    assert abs(warm_holder.displacement_m) < 1e-9
    # the holder's own growth alone: alpha_h (T_h - T_initial) L_h (exact: the model adds it)
    assert warm_holder.sensor_displacement_m - cold_holder.sensor_displacement_m == pytest.approx(
        a * dT * rig.displacement_sensor.holder_length_m, rel=1e-9)


def test_the_thread_mount_reports_the_displacement(model):
    r = model.solve(None, 3000.0, sensor_holder_temperature_K=320.0)
    assert r.sensor_displacement_m == r.displacement_m
