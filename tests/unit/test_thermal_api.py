"""The thermal model's API as docs/interfaces.md fixes it, and its input errors.

References: docs/interfaces.md (ballscrew_thermal), thesis §3.2 (post-processing).
"""
from __future__ import annotations


import numpy as np
import pandas as pd
import pytest

from ballscrew_rig import PendulumCycle, UserInputError, default_rig_path, load_rig
from ballscrew_thermal import ThermalInputs, ThermalModel, coupling_node_table, postprocess_sensor_log

OUTPUT_KEYS = {f"T{i}" for i in range(1, 19)} | {
    "fixed_bearing_heat_W", "loose_bearing_heat_W", "nut_screw_heat_W", "convective_loss_W", "sink_loss_W",
    "stored_energy_J", "heat_in_J", "heat_out_J", "energy_balance_rel"}


@pytest.fixture(scope="module")
def rig():
    return load_rig(default_rig_path())


@pytest.fixture(scope="module")
def model(rig):
    return ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=1.0, initial_temperature_K=293.15)


def _inputs(rig, speed=52.36, torque=0.45):
    return ThermalInputs(speed, float(np.mean(rig.nut_center_range_m())), torque, 293.15)


def test_outputs_have_the_documented_names(rig, model):
    model.reset()
    model.step(5.0, _inputs(rig))
    out = model.outputs()
    assert set(out) == OUTPUT_KEYS
    assert model.time_s == pytest.approx(5.0)
    assert out["T11"] == out["T12"] == 293.15          # ambient sensors
    assert out["fixed_bearing_heat_W"] > 0 and out["nut_screw_heat_W"] > 0


def test_coupling_table_matches_coupling_temperatures(rig, model):
    table = coupling_node_table(rig)
    temps = model.coupling_temperatures()
    assert set(table) == set(temps) == {"spindle", "nut", "counternut"}
    for key in table:
        assert table[key].shape == (temps[key].size, 2)
    z, r = table["spindle"][:, 0], table["spindle"][:, 1]
    assert z.min() == 0.0 and z.max() == pytest.approx(rig.spindle.length_m)
    assert r.max() == pytest.approx(rig.spindle.section("thread").outer_diameter_m / 2)
    nut = table["nut"]       # test nut in its own frame: centred, bore to outer radius
    assert nut[:, 0].min() == pytest.approx(-rig.nuts.test_nut.length_m / 2)
    assert nut[:, 1].min() == pytest.approx(rig.nuts.test_nut.inner_diameter_m / 2)
    # the order is the model's: a spindle heated at one end is hotter at the nodes with small z
    model.reset()
    model.step(600.0, _inputs(rig, speed=100.0, torque=0.0))
    t = model.coupling_temperatures()["spindle"]
    assert t[z < 0.1].mean() > t[z > 0.6].mean()


def test_state_rollback_reproduces_the_run(rig, model):
    model.reset()
    model.step(30.0, _inputs(rig))
    state = model.get_state()
    model.step(50.0, _inputs(rig, torque=0.6))
    first = model.outputs()
    model.set_state(state)
    assert model.time_s == pytest.approx(30.0)
    model.step(50.0, _inputs(rig, torque=0.6))
    assert model.outputs() == pytest.approx(first, rel=1e-12, abs=1e-12)


@pytest.mark.slow
def test_step_length_is_independent_of_the_internal_increment(rig):
    a = ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=1.0)
    b = ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=1.0)
    a.step(10.0, _inputs(rig))
    for _ in range(4):
        b.step(2.5, _inputs(rig))     # 2 full increments + a 0.5 s one each
    assert b.time_s == pytest.approx(10.0)
    # same total heat; temperatures agree to the O(dt) difference of the partial increments
    assert b.outputs()["heat_in_J"] == pytest.approx(a.outputs()["heat_in_J"], rel=1e-12)
    assert abs(b.outputs()["T1"] - a.outputs()["T1"]) < 2e-3


def test_simulate_returns_a_dataframe_of_sensors_and_heat_flows(rig, model):
    model.reset()
    cycle = PendulumCycle(0.5, 52.36, 100.0, 1.0, rig.nut_center_range_m()[0], rig.spindle.thread.lead_m)
    log = model.simulate(cycle, 120.0, lambda w: 0.3 + 0.003 * w, 293.15, 30.0)
    assert isinstance(log, pd.DataFrame)
    assert list(log["time_s"]) == [0.0, 30.0, 60.0, 90.0, 120.0]
    assert {"T1", "T18", "nut_screw_heat_W", "convective_loss_W"} <= set(log.columns)
    # mean heat input equals the cycle's: integral of M |omega| factor over time
    heat = log["heat_in_J"].iloc[-1]
    p = rig.thermal_parameters.calibrated
    angle = cycle.angle_travelled(120.0)
    assert heat > (0.3 * p.nut_screw_factor + rig.bearings.fixed.reference_torque_Nm * p.fix_bearing_factor) * angle


@pytest.mark.parametrize("kwargs, key", [
    (dict(time_increment_s=-1.0), "time_increment_s"),
    (dict(initial_temperature_K=20.0), "initial_temperature_K"),
    (dict(nut_path_samples=0), "nut_path_samples"),
])
def test_bad_model_settings_name_the_key(rig, kwargs, key):
    with pytest.raises(UserInputError, match=key):
        ThermalModel(rig, rig.thermal_parameters.calibrated, **kwargs)


def test_bad_parameters_and_inputs_name_the_key(rig, model):
    bad = rig.thermal_parameters.calibrated.model_copy(update={"alpha_sink_W_m2K": -1.0})
    with pytest.raises(UserInputError, match="alpha_sink_W_m2K"):
        ThermalModel(rig, bad)
    with pytest.raises(UserInputError, match="ambient_temperature_K"):
        ThermalInputs(10.0, 0.8, 0.4, 20.0)         # degC instead of K
    with pytest.raises(UserInputError, match="nut_friction_torque_Nm"):
        ThermalInputs(10.0, 0.8, -0.4, 293.15)
    with pytest.raises(UserInputError, match="nut_position_m"):
        model.step(1.0, ThermalInputs(10.0, 0.1, 0.4, 293.15))
    with pytest.raises(UserInputError, match="dt_s"):
        model.step(0.0, _inputs(rig))


def test_postprocessing_removes_start_offsets():
    log = pd.DataFrame({"time_s": [0, 1, 2], "T1": [21.0, 22.0, 23.0], "T11": [19.8, 19.9, 20.0],
                        "T12": [20.2, 20.1, 20.0], "T5": [20.5, 20.5, 20.6]})
    out = postprocess_sensor_log(log)
    # thesis §3.2: ambient = mean(T11, T12) at t = 0 = 20.0; every sensor starts at it
    assert list(out["T1"]) == pytest.approx([20.0, 21.0, 22.0])
    assert list(out["T5"]) == pytest.approx([20.0, 20.0, 20.1])
    assert out["T11"].iloc[0] == pytest.approx(20.0) and out["T12"].iloc[0] == pytest.approx(20.0)
    assert list(out["time_s"]) == [0, 1, 2]
    with pytest.raises(UserInputError, match="T11"):
        postprocess_sensor_log(pd.DataFrame({"T1": [1.0]}))


@pytest.mark.slow
def test_simulate_in_chunks_with_cycle_offset_equals_one_run(rig):
    cycle = PendulumCycle(0.5, 52.36, 100.0, 1.0, rig.nut_center_range_m()[0], rig.spindle.thread.lead_m)
    whole = ThermalModel(rig, rig.thermal_parameters.calibrated)
    whole.simulate(cycle, 300.0, 0.45, 293.15, 60.0)
    chunked = ThermalModel(rig, rig.thermal_parameters.calibrated)
    for k in range(30):
        chunked.simulate(cycle, 10.0, 0.45, 293.15, 10.0, cycle_time_offset_s=10.0 * k)
    # the blocked stepping does not depend on how the run is cut (convection refresh by model time)
    assert chunked.outputs() == pytest.approx(whole.outputs(), rel=1e-12, abs=1e-9)


def test_system_is_immutable_and_the_state_is_a_picklable_value(rig, model):
    """The split of system and state: the system (matrices, factorisation, contacts) cannot change, the state
    is everything get_state/set_state carry and survives pickling exactly."""
    import dataclasses
    import pickle

    system = model.system
    with pytest.raises(dataclasses.FrozenInstanceError):
        system.capacity = system.capacity * 2
    with pytest.raises(ValueError):
        system.capacity[0] = 1.0                 # read-only arrays
    with pytest.raises(ValueError):
        system.factor(system.time_increment_s).factor[0, 0] = 1.0
    model.reset()
    model.step(20.0, _inputs(rig))
    state = pickle.loads(pickle.dumps(model.get_state()))
    model.step(40.0, _inputs(rig, torque=0.6))
    first = model.outputs()
    model.set_state(state)
    model.step(40.0, _inputs(rig, torque=0.6))
    assert model.outputs() == first                  # bit for bit
    assert model.system is system                    # stepping and rollback never rebuild the system
