"""API of the mechanical model (docs/interfaces.md) and the behaviour of its jobs."""
import numpy as np
import pytest

from ballscrew_mechanical import SCREW, ConvergenceError, MechanicalModel, MechanicalOptions
from ballscrew_rig import UserInputError, default_rig_path, load_rig


@pytest.fixture(scope="module")
def rig():
    return load_rig(default_rig_path())


@pytest.fixture(scope="module")
def model(rig):
    return MechanicalModel(rig, MechanicalOptions())


def _nodes(rig):
    """Synthetic coupling nodes: a structured (z, r) grid over each body (until the thermal model's table)."""
    sp = rig.spindle
    z, r = np.meshgrid(np.linspace(0, sp.length_m, 305), [0.0, 0.01, 0.0173])
    nut = rig.nuts.test_nut
    zn, rn = np.meshgrid(np.linspace(-nut.length_m / 2, nut.length_m / 2, 11), [0.02, 0.026, 0.0315])
    grid = np.c_[zn.ravel(), rn.ravel()]
    return {"spindle": np.c_[z.ravel(), r.ravel()], "nut": grid, "counternut": grid.copy()}


def test_options_are_frozen_and_bad_values_raise_user_input_error():
    o = MechanicalOptions()
    with pytest.raises(Exception):
        o.load_steps = 3
    for bad in ({"mapping": "nearest"}, {"friction_model": "coulomb"}, {"load_job": "dynamic"},
                {"load_steps": 0}, {"minimum_nodes": 0}, {"friction_parameters": "mine"}, {"loadsteps": 2}):
        with pytest.raises(UserInputError, match=next(iter(bad))[:6]):
            MechanicalOptions(**bad)


def test_cold_unloaded_state_is_the_zero_and_carries_the_preload(rig, model):
    r = model.solve(None, 0.0)
    assert r.displacement_m == 0.0 or abs(r.displacement_m) < 1e-12
    assert r.preload_force_N == pytest.approx(rig.preload.force_N, rel=1e-9)
    n = rig.nuts.test_nut.balls + rig.nuts.counter_nut.balls
    assert r.balls.normal_force_N.shape == (n, 2) and r.balls.axial_position_m.shape == (n,)
    for arr in (r.balls.contact_angle_rad, r.balls.max_pressure_Pa, r.balls.semi_axis_a_m, r.balls.semi_axis_b_m):
        assert arr.shape == (n, 2) and np.all(arr > 0)
    # the nut (conformal, concave) contact has a larger ellipse and lower pressure than the screw one
    assert np.all(r.balls.max_pressure_Pa[:, 1] < r.balls.max_pressure_Pa[:, 0])
    # the axial force of each nut's balls balances the preload (spacer) force: 1e-3 relative
    # (the helix turns a small part into torque, which the anti-rotation takes)
    assert r.residual_N <= model.options.force_tolerance_N


@pytest.mark.slow
def test_displacement_grows_with_load_and_the_counter_nut_unloads(model):
    res = model.load_sweep([1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0])
    d = [r.displacement_m for r in res]
    p = [r.preload_force_N for r in res]
    assert all(b > a for a, b in zip(d, d[1:])) and d[0] > 0
    assert all(b < a for a, b in zip(p, p[1:]))
    r = res[-1]
    test_nut, counter = r.balls.nut_index == 0, r.balls.nut_index == 1
    assert r.balls.normal_force_N[test_nut, SCREW].mean() > r.balls.normal_force_N[counter, SCREW].mean()
    # displacement of a preloaded pair: a few um for 6 kN
    assert 1e-6 < d[-1] < 2e-5


@pytest.mark.slow
def test_static_explicit_drifts_but_stays_close_to_static_implicit(rig):
    imp = MechanicalModel(rig, MechanicalOptions(load_job="static_implicit", load_steps=5)).solve(None, 6000.0)
    exp = MechanicalModel(rig, MechanicalOptions(load_job="static_explicit", load_steps=50)).solve(None, 6000.0)
    assert exp.displacement_m == pytest.approx(imp.displacement_m, rel=0.02)
    assert imp.residual_N <= 1e-3 < exp.residual_N


@pytest.mark.slow
def test_static_explicit_with_too_few_steps_fails_loudly(rig):
    """Static Explicit with 5 load steps to 20 kN (beyond the counter nut's lift-off at
    2^1.5 x preload = 7 kN) ends with a negative preload (-960 N) far out of equilibrium; its final
    equilibrium residual is checked: a ConvergenceError names the residual, load_steps and the remedy. With
    enough steps it agrees with Static Implicit (displacement 0.1 %, preload 1 % = the tolerance's
    documented accuracy)."""
    m = MechanicalModel(rig, MechanicalOptions(load_job="static_explicit", load_steps=5))
    with pytest.raises(ConvergenceError, match=r"Static Explicit with load_steps = 5 ends .* N out of equilibrium"
                                               r".*more load_steps, or load_job static_implicit"):
        m.solve(None, 20000.0)
    imp = MechanicalModel(rig, MechanicalOptions()).solve(None, 20000.0)
    exp = MechanicalModel(rig, MechanicalOptions(load_job="static_explicit", load_steps=50)).solve(None, 20000.0)
    assert exp.residual_N <= 1.0
    assert exp.displacement_m == pytest.approx(imp.displacement_m, rel=1e-3)
    assert exp.preload_force_N == pytest.approx(imp.preload_force_N, rel=0.01, abs=0.01 * rig.preload.force_N)


def test_a_failing_step_names_step_iterations_and_residual(rig):
    m = MechanicalModel(rig, MechanicalOptions(max_iterations=1, force_tolerance_N=1e-3, load_steps=2))
    m.solve(None, 0.0)
    with pytest.raises(ConvergenceError, match=r"load step 1/2.*1 Newton iterations, residual"):
        m.solve(None, 6000.0)


def test_a_non_finite_residual_fails_at_once_naming_it(rig):
    """Temperatures of 1e308 K overflow the thermal forces: the residual is NaN, which Newton never
    recovers from, so the solve stops at iteration 0 with the residual in the message (before: 50
    iterations x 30 line-search halvings, 10-40 s inside an FMU step)."""
    from ballscrew_thermal import coupling_node_table

    nodes = {k: np.asarray(v, float) for k, v in coupling_node_table(rig).items()}
    m = MechanicalModel(rig, MechanicalOptions(), nodes)
    hot = {k: np.full(len(v), 1e308) for k, v in nodes.items()}
    with np.errstate(all="ignore"), pytest.raises(ConvergenceError, match=r"residual nan after 0 Newton iterations"):
        m.solve(hot, 0.0, 0.0, 0.9)


def test_warm_start_reuses_the_previous_equilibrium(model):
    model.solve(None, 3000.0)
    again = model.solve(None, 0.0)
    assert again.iterations == 0


def test_bad_inputs_raise_user_input_error(rig, model):
    with pytest.raises(UserInputError, match="nut_position_m"):
        model.solve(None, 0.0, 0.0, 0.05)
    with pytest.raises(UserInputError, match="coupling_nodes"):
        model.solve({"spindle": np.ones(3), "nut": np.ones(3), "counternut": np.ones(3)}, 0.0)
    with pytest.raises(UserInputError, match="axial_load_N"):
        model.solve(None, float("nan"))
    with pytest.raises(UserInputError, match="coupling_nodes"):
        MechanicalModel(rig, MechanicalOptions(), {"spindle": np.zeros((4, 2))})


@pytest.mark.slow
def test_coupling_temperatures_are_mapped_onto_the_elements(rig):
    """Element temperature = the mapped coupling temperature (no initial + mapped -
    ambient). Coupling temperatures uniformly at 25 degC, initial 25 degC, equal a run with every
    element at 25 degC (the mapping's rows sum to 1: equal to rounding, 1e-15 m); thermal strain is
    relative to the rig's 20 degC assembly temperature, and with the radial expansion (default) a
    uniform 25 degC all-steel rig is force free: preload and displacement as at 20 degC (1e-5
    relative: the 5 K growth changes the Hertz geometry by alpha dT = 6e-5)."""
    nodes = _nodes(rig)
    m = MechanicalModel(rig, MechanicalOptions(mapping="weighted_mean_v2"), nodes)
    T25 = 298.15
    T = {k: np.full(len(v), T25) for k, v in nodes.items()}
    r = m.solve(T, 2000.0, 0.0, None, initial_temperature_K=T25)
    const = m.solve_element_temperatures({k: T25 for k in nodes}, 2000.0, 0.0, None, initial_temperature_K=T25)
    assert r.element_temperatures_K["nut"] == pytest.approx(np.full(10, T25), abs=1e-9)
    assert r.displacement_m == pytest.approx(const.displacement_m, abs=1e-15)
    assert r.preload_force_N == pytest.approx(const.preload_force_N, abs=1e-6)
    cold20 = m.solve(None, 2000.0)
    assert rig.assembly_temperature_K == 293.15
    assert r.preload_force_N == pytest.approx(cold20.preload_force_N, rel=1e-5)
    assert r.displacement_m == pytest.approx(cold20.displacement_m, rel=1e-4)
    unloaded = m.solve(T, 0.0, 0.0, None, initial_temperature_K=T25)
    assert unloaded.preload_force_N == pytest.approx(rig.preload.force_N, rel=1e-6)
    assert abs(unloaded.displacement_m) < 1e-12 and abs(unloaded.sensor_displacement_m) < 1e-12
    # nut system 2 K above the rest: displacement grows (thesis §6.5, Fig. 48: warm > cold)
    T["nut"] += 2.0
    T["counternut"] += 2.0
    warm = m.solve(T, 2000.0, 0.0, None, initial_temperature_K=T25)
    assert warm.displacement_m > r.displacement_m
    assert warm.element_temperatures_K["nut"] == pytest.approx(np.full(10, T25 + 2.0))
    with pytest.raises(UserInputError, match="temperatures\\['nut'\\]"):
        m.solve({**T, "nut": np.full(3, 300.0)}, 0.0)


def test_nut_position_changes_which_spindle_temperatures_load_the_balls(rig):
    # Figs. 51, 52 (MTPlus: axial thermal loads only, rigid rings): with a spindle temperature
    # gradient the contact loads depend on the nut position
    model = MechanicalModel(rig, MechanicalOptions(radial_thermal_expansion=False, ring_compliance=False))
    zc = model.bodies["spindle"].element_centre_m
    T = {"spindle": 293.15 + 2.0 * (zc > 0.9), "nut": 293.15, "counternut": 293.15}
    a = model.solve_element_temperatures(T, nut_position_m=0.6)
    b = model.solve_element_temperatures(T, nut_position_m=0.9)
    c = model.solve_element_temperatures(T, nut_position_m=1.1)
    # nut at 0.6: cold spindle under it, preload unchanged; at 1.1: the whole nut system sits on
    # the 2 K warmer spindle, which grows against the cold nuts and relieves the preload; at 0.9 the
    # step lies under the test nut: in between
    assert a.preload_force_N == pytest.approx(rig.preload.force_N, rel=1e-6)
    assert a.preload_force_N > b.preload_force_N > c.preload_force_N


@pytest.mark.slow
def test_the_thermal_models_coupling_node_table_maps(rig):
    # the real coupling nodes (ballscrew_thermal.coupling_node_table): every mapping runs, and a
    # uniform field gives the run with every element at that temperature (1e-15 m: rounding)
    thermal = pytest.importorskip("ballscrew_thermal")
    nodes = thermal.coupling_node_table(rig)
    const = MechanicalModel(rig, MechanicalOptions()).solve_element_temperatures(
        {k: 296.0 for k in nodes}, 1000.0, 0.0, None, initial_temperature_K=296.0)
    for method in ("interpolation", "node_average", "weighted_mean", "weighted_mean_v2"):
        m = MechanicalModel(rig, MechanicalOptions(mapping=method), nodes)
        T = {k: np.full(len(v), 296.0) for k, v in nodes.items()}
        r = m.solve(T, 1000.0, 0.0, None, initial_temperature_K=296.0)
        assert r.displacement_m == pytest.approx(const.displacement_m, abs=1e-15)


@pytest.mark.slow
def test_warm_solves_along_the_travel_do_not_depend_on_the_solve_history(rig):
    """An elastic model's equilibrium is a function of its loads only (regression: a new nut
    position after a warm solve started its cold preload equilibrium from the warm state and did
    not converge). Reference: the same solve on a fresh model; tolerance 1e-6 relative (Newton
    force criterion 1e-3 N over a contact stiffness ~1e9 N/m: ~1e-12 m on ~1e-6 m)."""
    from ballscrew_thermal import coupling_node_table

    nodes = coupling_node_table(rig)
    warm = {k: np.full(len(v), 293.15 + (6.0 if k == "spindle" else 8.0)) for k, v in nodes.items()}
    along = MechanicalModel(rig, MechanicalOptions(), nodes)
    positions = (0.65, 0.90, 1.15)
    sequential = [along.solve(warm, 2000.0, 52.36, z, initial_temperature_K=293.15) for z in positions]
    for z, res in zip(positions, sequential):
        fresh = MechanicalModel(rig, MechanicalOptions(), nodes).solve(warm, 2000.0, 52.36, z,
                                                                       initial_temperature_K=293.15)
        assert res.displacement_m == pytest.approx(fresh.displacement_m, rel=1e-6, abs=1e-12)
        assert res.preload_force_N == pytest.approx(fresh.preload_force_N, rel=1e-6)
