"""The mechanical FMU's model adapter alone (no FMI library): it solves like
``MechanicalModel.solve``, its element temperatures are the model's mapped temperatures (thesis
§6.3), and its array sizes come from the coupling table and the rig.

The adapter is built on a resources folder like an FMU's (``rig.yaml``, ``coupling_nodes.json``
written by the builder's own ``coupling_table_json``).
"""
from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
from ballscrew_rig import default_rig_path, load_rig
from ballscrew_slave.variables import BALL_OUTPUTS
from ballscrew_rig.friction_curve import friction_curve_speeds_rad_s
from ballscrew_rig.vocabulary import COUPLING_COMPONENTS

RTOL = 1e-12
"""Adapter vs the model called directly: the same arithmetic on the same inputs (1e-12)."""


@pytest.fixture(scope="module")
def resources(tmp_path_factory):
    from ballscrew_cosim.fmi.build import coupling_table_json

    folder = tmp_path_factory.mktemp("mechanical_resources")
    (folder / "rig.yaml").write_bytes(default_rig_path().read_bytes())
    (folder / "coupling_nodes.json").write_text(coupling_table_json(default_rig_path()), encoding="utf-8")
    return folder


def _adapter(resources):
    from ballscrew_mechanical.fmu_adapter import MechanicalAdapter

    log: list[tuple[str, bool]] = []
    adapter = MechanicalAdapter(resources, lambda message, is_error: log.append((message, is_error)))
    return adapter, {spec.name: spec for spec in adapter.variables()}, log


def _nodes(resources) -> dict[str, np.ndarray]:
    table = json.loads((resources / "coupling_nodes.json").read_text(encoding="utf-8"))
    return {k: np.asarray(table[k], dtype=float) for k in COUPLING_COMPONENTS}


def _warm_field(nodes) -> dict[str, np.ndarray]:
    """A smooth non-uniform field [K]: the spindle warmer towards the nut, the nuts warmer inside."""
    z = nodes["spindle"][:, 0]
    field = {"spindle": 293.15 + 6.0 * np.exp(-((z - z.mean()) / (0.2 * np.ptp(z))) ** 2)}
    for k in ("nut", "counternut"):
        z, r = nodes[k][:, 0], nodes[k][:, 1]
        field[k] = 298.0 + 2.0 * (r.max() - r) / np.ptp(r) + 500.0 * z
    return field


def _set(specs, temperatures, axial_load, speed, position, holder):
    for comp in COUPLING_COMPONENTS:
        specs[f"{comp}.T"].setter(np.array(temperatures[comp], dtype=float))
    for name, value in (("axial_load", axial_load), ("spindle_speed", speed), ("nut_position", position),
                        ("sensor_holder_temperature", holder)):
        specs[name].setter(float(value))


def test_adapter_solves_like_the_model_called_directly(resources):
    from ballscrew_mechanical.model import MechanicalModel
    from ballscrew_mechanical.options import MechanicalOptions

    rig = load_rig(default_rig_path())
    nodes = _nodes(resources)
    field = _warm_field(nodes)
    position = rig.spindle.travel_region.z_start_m + 0.4 * (rig.spindle.travel_region.z_end_m
                                                           - rig.spindle.travel_region.z_start_m)
    adapter, specs, log = _adapter(resources)
    _set(specs, field, 2500.0, 104.7, position, 294.0)
    adapter.initialise()
    adapter.refresh()
    direct = MechanicalModel(rig, MechanicalOptions(), nodes).solve(  # a model of its own, the adapter's defaults
        field, 2500.0, 104.7, position, initial_temperature_K=293.15, sensor_holder_temperature_K=294.0)
    assert specs["solver_status"].getter() == 0 and not [m for m, e in log if e], log
    for name, expected in (("displacement", direct.displacement_m), ("sensor_displacement", direct.sensor_displacement_m),
                           ("preload_force", direct.preload_force_N), ("nut_friction_torque", direct.nut_friction_torque_Nm)):
        assert specs[name].getter() == pytest.approx(expected, rel=RTOL), name
    assert abs(direct.displacement_m) > 1e-7  # a warm, loaded state: the comparison is not of zeros
    assert specs["solver_iterations"].getter() == direct.iterations
    np.testing.assert_allclose(specs["nut_friction_curve.torque"].getter(), direct.nut_friction_curve_Nm, rtol=RTOL)
    for fmi_name, key, _, _ in BALL_OUTPUTS:
        want = np.asarray(getattr(direct.balls, key), dtype=float)
        want = want[:, 0] if want.ndim == 2 else want  # the ball-screw contact (module docstring)
        np.testing.assert_allclose(specs[f"ball.{fmi_name}"].getter(), want, rtol=RTOL, atol=0.0, err_msg=fmi_name)
    for comp in COUPLING_COMPONENTS:
        np.testing.assert_allclose(specs[f"{comp}.element_T"].getter(), direct.element_temperatures_K[comp],
                                   rtol=RTOL, err_msg=comp)


def test_element_temperatures_are_the_mapped_coupling_temperatures(resources):
    """A uniform field maps to that temperature in every element (every mapping row sums to 1,
    thesis §6.3; up to the round-off of the row sum, 1e-14 relative); a warm field maps to the
    mapping of ``ballscrew_mechanical.mapping`` on the table's nodes and the model's element edges."""
    from ballscrew_mechanical.mapping import map_to_elements

    nodes = _nodes(resources)
    adapter, specs, _ = _adapter(resources)
    rig = load_rig(default_rig_path())
    position = 0.5 * (rig.spindle.travel_region.z_start_m + rig.spindle.travel_region.z_end_m)
    _set(specs, {k: np.full(len(v), 307.5) for k, v in nodes.items()}, 0.0, 0.0, position, 293.15)
    adapter.initialise()
    adapter.refresh()
    for comp in COUPLING_COMPONENTS:
        element_T = specs[f"{comp}.element_T"].getter()
        assert element_T.shape == (specs[f"{comp}.element_T"].size,)
        np.testing.assert_allclose(element_T, 307.5, rtol=1e-14, atol=0.0, err_msg=comp)

    field = _warm_field(nodes)
    _set(specs, field, 0.0, 0.0, position, 293.15)
    adapter.refresh()
    for comp in COUPLING_COMPONENTS:
        mapped = map_to_elements("weighted_mean_v2", adapter._model.element_edges(comp), nodes[comp], field[comp], 30)
        np.testing.assert_allclose(specs[f"{comp}.element_T"].getter(), mapped, rtol=1e-14, atol=0.0, err_msg=comp)
        assert np.ptp(mapped) > 0.1  # the field is not uniform on the elements either


def test_array_sizes_come_from_the_coupling_table_and_the_rig(resources):
    from ballscrew_mechanical.model import MechanicalModel
    from ballscrew_mechanical.options import MechanicalOptions

    rig = load_rig(default_rig_path())
    table = json.loads((resources / "coupling_nodes.json").read_text(encoding="utf-8"))
    _, specs, _ = _adapter(resources)
    for comp in COUPLING_COMPONENTS:
        assert specs[f"{comp}.T"].size == len(table[comp])
    assert {specs[f"ball.{n}"].size for n, *_ in BALL_OUTPUTS} == {rig.balls_total}
    curve = friction_curve_speeds_rad_s(rig)
    assert specs["nut_friction_curve.torque"].size == specs["nut_friction_curve.speed"].size == curve.size
    np.testing.assert_array_equal(specs["nut_friction_curve.speed"].getter(), curve)
    model = MechanicalModel(rig, MechanicalOptions(), _nodes(resources))
    for comp in COUPLING_COMPONENTS:  # one temperature per beam element: the element edges minus one
        assert specs[f"{comp}.element_T"].size == len(model.element_edges(comp)) - 1
    assert specs["nut.element_T"].size == specs["counternut.element_T"].size == MechanicalOptions().nut_elements
    assert all(spec.unit for spec in specs.values() if spec.kind == "Real"), "every Real variable has a unit"


def test_fmi2_order_is_the_registration_order(resources):
    """FMI 2 value references follow ``variables()``: the names up to the friction curve in the order
    the FMU has always had (so their value references are unchanged); then the per-ball outputs
    field by field (before: ball by ball, the one accepted change), then the new element temperatures."""
    adapter, specs, _ = _adapter(resources)
    names = [n for spec in adapter.variables() for n in spec.fmi2_names()]
    sizes = {k: specs[f"{k}.T"].size for k in COUPLING_COMPONENTS}
    n_balls, n_curve = specs["ball.normal_force"].size, specs["nut_friction_curve.torque"].size
    before = [f"{k}.T[{i + 1}]" for k in COUPLING_COMPONENTS for i in range(sizes[k])]
    before += ["axial_load", "spindle_speed", "nut_position", "sensor_holder_temperature", "mapping",
               "friction_model", "friction_parameters", "load_job", "friction_scaling", "minimum_nodes", "load_steps",
               "preload", "initial_temperature", "radial_thermal_expansion", "ring_compliance", "rig", "displacement",
               "sensor_displacement", "spindle_windup", "preload_force", "nut_friction_torque", "solver_residual", "solver_iterations",
               "solver_status"]
    before += [f"nut_friction_curve.{q}[{k + 1}]" for q in ("torque", "speed") for k in range(n_curve)]
    balls = [f"ball[{j + 1}].{n}" for n, *_ in BALL_OUTPUTS for j in range(n_balls)]
    elements = [f"{k}.element_T[{i + 1}]" for k in COUPLING_COMPONENTS for i in range(specs[f"{k}.element_T"].size)]
    assert names == before + balls + elements


def test_a_failed_solve_gives_nan_outputs_status_1_and_an_error_then_recovers(resources):
    nodes = _nodes(resources)
    adapter, specs, log = _adapter(resources)
    rig = load_rig(default_rig_path())
    position = 0.5 * (rig.spindle.travel_region.z_start_m + rig.spindle.travel_region.z_end_m)
    field = {k: np.full(len(v), 300.0) for k, v in nodes.items()}
    field["nut"][2] = 0.0
    _set(specs, field, 0.0, 0.0, position, 293.15)
    adapter.initialise()
    adapter.refresh()
    assert specs["solver_status"].getter() == 1
    assert log == [("input nut.T[3] = 0.0 K; allowed: a temperature > 0 K", True)]
    assert adapter.undefined_outputs_reason() == log[0][0]
    for spec in specs.values():
        if spec.causality == "output" and spec.kind == "Real" and spec.variability != "constant":
            assert np.all(np.isnan(spec.getter())), spec.name
    field["nut"][2] = 300.0
    specs["nut.T"].setter(field["nut"].copy())
    adapter.refresh()
    assert specs["solver_status"].getter() == 0 and np.isfinite(specs["displacement"].getter())
    np.testing.assert_allclose(specs["nut.element_T"].getter(), 300.0, rtol=1e-14)


@pytest.mark.slow
def test_a_pickled_model_state_reproduces_the_next_solve(resources):
    """model_state -> picklable_model_state -> pickle round trip -> set_model_state: the next solve
    equals the one after the capture bit for bit (Newton starts from the restored warm vectors)."""
    from ballscrew_mechanical.fmu_adapter import MechanicalAdapter

    nodes = _nodes(resources)
    adapter, specs, _ = _adapter(resources)
    rig = load_rig(default_rig_path())
    position = 0.5 * (rig.spindle.travel_region.z_start_m + rig.spindle.travel_region.z_end_m)
    field = _warm_field(nodes)
    _set(specs, field, 1000.0, 50.0, position, 293.15)
    adapter.initialise()
    adapter.refresh()
    saved = pickle.loads(pickle.dumps(MechanicalAdapter.picklable_model_state(dict(adapter.model_state()))))
    specs["axial_load"].setter(3000.0)
    adapter.refresh()
    first = specs["displacement"].getter()
    for comp in COUPLING_COMPONENTS:  # move on: another field and load change the warm-start vectors
        specs[f"{comp}.T"].setter(field[comp] + 4.0)
    specs["axial_load"].setter(-2000.0)
    adapter.refresh()
    for comp in COUPLING_COMPONENTS:
        specs[f"{comp}.T"].setter(field[comp].copy())
    specs["axial_load"].setter(3000.0)
    adapter.refresh()
    unrestored = specs["displacement"].getter()
    specs["axial_load"].setter(1000.0)  # the front end sets the settable variables, then the model state
    adapter.set_model_state(saved)
    specs["axial_load"].setter(3000.0)
    adapter.refresh()
    assert specs["displacement"].getter() == first
    assert unrestored != first  # without the restore the warm start differs (so the test can fail)


def test_a_rig_parameter_with_other_array_sizes_is_refused_at_initialisation(resources, tmp_path):
    """The arrays have the embedded rig's sizes (fixed per build): a ``rig`` whose spindle is 10 mm
    longer has 2 more spindle elements (5 mm elements, MechanicalOptions) and is refused, naming the
    parameter; the embedded rig's own file is accepted."""
    text = default_rig_path().read_text(encoding="utf-8")
    longer = text.replace("length_m: {value: 1.520", "length_m: {value: 1.530").replace(
        "z_end_m: {value: 1.520", "z_end_m: {value: 1.530")
    assert longer.count("1.530") == 2
    variant = tmp_path / "longer_spindle.yaml"
    variant.write_text(longer, encoding="utf-8")
    adapter, specs, _ = _adapter(resources)
    specs["rig"].setter(str(variant))
    n = specs["spindle.element_T"].size
    with pytest.raises(ValueError, match=rf"parameter rig = .*longer_spindle.yaml.*'spindle.element_T': {n + 2}"):
        adapter.initialise()
    specs["rig"].setter(str(default_rig_path()))
    adapter.initialise()
