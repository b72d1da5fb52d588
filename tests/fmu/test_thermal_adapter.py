"""The thermal FMU's model adapter alone, without an FMI front end: its variables come from
the rig and the coupling table, carry units, and driving it step by step is the thermal model itself.

References: ``ThermalModel.simulate`` over the whole run (internal-cycle mode; chunked simulate equals
one call, tests/unit/test_thermal_cycle_heat.py) and ``ThermalModel.step`` with the same held inputs
(external-input mode), on a model built independently of the adapter; the coupling-node table from
the rig geometry (``coupling_node_table``), not from the JSON the adapter reads.
"""
from __future__ import annotations

import math
import pickle
import shutil

import numpy as np
import pytest
from ballscrew_cosim.fmi.build import coupling_table_json
from ballscrew_cosim.fmi.model_description import UNIT_DEFINITIONS
from ballscrew_rig import PendulumCycle
from ballscrew_slave.variables import THERMAL_PARAMETERS, THERMAL_SCALAR_OUTPUTS
from ballscrew_rig.friction_curve import (
    FRICTION_CURVE_VARIABLE,
    FrictionCurve,
    friction_curve_speeds_rad_s,
)
from ballscrew_rig.vocabulary import COUPLING_COMPONENTS, SENSOR_NAMES
from ballscrew_thermal import ThermalInputs, ThermalModel, coupling_node_table
from ballscrew_thermal.fmu_adapter import ThermalAdapter

RPM = 2 * math.pi / 60
STEP_S = 7.0
"""Communication step: 7 thermal increments, so the cycle's ramps and dwells fall inside steps."""
TORQUE = f"{FRICTION_CURVE_VARIABLE}.torque"
SPEED = f"{FRICTION_CURVE_VARIABLE}.speed"


@pytest.fixture(scope="module")
def resources(tmp_path_factory, rig_path):
    """An FMU's resources folder as the build writes it: the rig and its coupling-node table."""
    folder = tmp_path_factory.mktemp("thermal_resources")
    shutil.copyfile(rig_path, folder / "rig.yaml")
    (folder / "coupling_nodes.json").write_text(coupling_table_json(rig_path), encoding="utf-8")
    return folder


@pytest.fixture(scope="module")
def reference_model(rig):
    """The thermal model with the adapter's default parameters, built without the adapter."""
    return ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=1.0, initial_temperature_K=293.15)


def _adapter(resources, log: list):
    adapter = ThermalAdapter(resources, lambda message, is_error: log.append((is_error, message)))
    return adapter, {spec.name: spec for spec in adapter.variables()}


def test_array_sizes_are_the_coupling_table_and_the_curve(resources, rig):
    """One array spec per coupling component, of the size of the rig's coupling-node table
    (``coupling_node_table`` of the rig geometry), and the friction curve's torques and speeds of
    the size of the rig's curve speeds; the getters return arrays of that size; the FMI 2 names
    are the element names ``spindle.T[1]`` ... (exact)."""
    _, specs = _adapter(resources, [])
    table = coupling_node_table(rig)
    for comp in COUPLING_COMPONENTS:
        spec = specs[f"{comp}.T"]
        assert spec.size == len(table[comp]) > 0
        assert np.shape(spec.getter()) == (len(table[comp]),)
        assert spec.fmi2_names() == tuple(f"{comp}.T[{i}]" for i in range(1, len(table[comp]) + 1))
    curve_size = friction_curve_speeds_rad_s(rig).size
    assert specs[TORQUE].size == specs[SPEED].size == curve_size
    assert specs[TORQUE].fmi2_names()[-1] == f"{TORQUE}[{curve_size}]"
    np.testing.assert_array_equal(specs[SPEED].getter(), friction_curve_speeds_rad_s(rig))
    np.testing.assert_array_equal(specs[TORQUE].getter(), FrictionCurve.measured(rig).torques_Nm)
    assert all(spec.size is None for spec in specs.values() if not spec.name.endswith((".T", TORQUE, SPEED)))


def test_every_real_spec_has_a_unit_the_build_defines(resources):
    """Every Real variable has a unit of ``build.UNIT_DEFINITIONS`` (Boolean and String none); the
    physical quantities by name: temperatures K, speeds rad/s, torques N.m, the parameters' and
    heat flows' units those of the shared tables (ballscrew_slave.variables)."""
    _, specs = _adapter(resources, [])
    for spec in specs.values():
        assert (spec.unit in UNIT_DEFINITIONS) if spec.kind == "Real" else spec.unit is None, spec.name
    temperatures = [*SENSOR_NAMES, "ambient_temperature", "initial_temperature",
                    *(f"{c}.T" for c in COUPLING_COMPONENTS)]
    assert {specs[n].unit for n in temperatures} == {"K"}
    assert {specs[n].unit for n in ("spindle_speed", "cycle_max_speed", "cycle_peak_speed", SPEED)} == {"rad/s"}
    assert {specs[n].unit for n in ("nut_friction_torque", TORQUE)} == {"N.m"}
    for name, _, unit, _ in THERMAL_PARAMETERS + THERMAL_SCALAR_OUTPUTS:
        assert specs[name].unit == unit, name


def _set(specs, values: dict) -> None:
    for name, value in values.items():
        specs[name].setter(value)


@pytest.mark.slow
def test_internal_cycle_steps_equal_simulate(resources, rig, reference_model):
    """Internal-cycle mode, 30 steps of 7 s with a friction curve rising 4x over the curve speeds set
    through the torque array: every sensor after every step, and the coupling temperatures at the
    end, equal one ``ThermalModel.simulate`` of the same cycle and curve to 1e-12 K (the same
    discretisation, chunked on the increment grid); the run heats (T1 rises > 0.01 K)."""
    cycle = PendulumCycle(0.5, 500 * RPM, 356 * RPM, 0.5, rig.nut_center_range_m()[0], rig.spindle.thread.lead_m)
    measured = FrictionCurve.measured(rig)
    curve = FrictionCurve(measured.speeds_rad_s, measured.torques_Nm * np.linspace(1.0, 4.0, measured.speeds_rad_s.size))
    log = []
    adapter, specs = _adapter(resources, log)
    _set(specs, {"internal_cycle": True, "cycle_travel_length": cycle.travel_length_m,
                 "cycle_max_speed": cycle.max_speed_rad_s, "cycle_acceleration": cycle.acceleration_rad_s2,
                 "cycle_dwell": cycle.dwell_s, "cycle_start_position": cycle.start_position_m,
                 TORQUE: curve.torques_Nm.copy()})
    adapter.initialise()
    rows = []
    for i in range(30):
        assert adapter.advance(i * STEP_S, STEP_S), log
        adapter.refresh()
        rows.append([specs[s].getter() for s in SENSOR_NAMES])
    reference_model.reset()
    expected = reference_model.simulate(cycle, 30 * STEP_S, curve, 293.15, record_every_s=STEP_S)
    diff = np.abs(np.array(rows) - expected[list(SENSOR_NAMES)].to_numpy()[1:])
    assert diff.max() < 1e-12, diff.max()
    for comp, temps in reference_model.coupling_temperatures().items():
        assert np.abs(specs[f"{comp}.T"].getter() - temps).max() < 1e-12, comp
    assert specs["cycle_nut_position"].getter() == cycle.nut_position(30 * STEP_S)
    assert specs["cycle_peak_speed"].getter() == cycle.peak_speed_rad_s
    assert expected["T1"].iloc[-1] - expected["T1"].iloc[0] > 0.01  # heated: the comparison means something
    assert log == []
    adapter.terminate()


def test_external_input_steps_equal_held_input_steps(resources, rig, reference_model):
    """External-input mode: three 5 s steps with held inputs (each a different value, so a swapped
    input would show) equal ``ThermalModel.step`` with the same ThermalInputs to 1e-12 K, every
    sensor and coupling temperature; the model may come from the pool of the previous test (reset
    to the initial state: the comparison checks that too)."""
    log = []
    adapter, specs = _adapter(resources, log)
    position = rig.nut_center_range_m()[0] + 0.1
    _set(specs, {"spindle_speed": -52.36, "nut_position": position, "nut_friction_torque": 0.45,
                 "ambient_temperature": 295.0})
    adapter.initialise()
    reference_model.reset()
    for i in range(3):
        assert adapter.advance(i * 5.0, 5.0), log
        reference_model.step(5.0, ThermalInputs(-52.36, position, 0.45, 295.0))
    adapter.refresh()
    outputs = reference_model.outputs()
    assert max(abs(specs[s].getter() - outputs[s]) for s in SENSOR_NAMES) < 1e-12
    for comp, temps in reference_model.coupling_temperatures().items():
        assert np.abs(specs[f"{comp}.T"].getter() - temps).max() < 1e-12, comp
    assert specs["cycle_nut_position"].getter() == position
    assert specs["cycle_peak_speed"].getter() == 52.36
    assert log == []
    adapter.terminate()


def test_model_state_restores_the_next_step(resources):
    """``model_state`` after a step, pickled as a front end serialises it, then restored: the next two
    steps repeat bit for bit (== on every sensor and coupling temperature: a rollback must be exact)."""
    adapter, specs = _adapter(resources, [])
    _set(specs, {"spindle_speed": 52.36, "nut_friction_torque": 0.45})
    adapter.initialise()
    assert adapter.advance(0.0, 4.0)
    saved = pickle.loads(pickle.dumps(adapter.picklable_model_state(adapter.model_state())))

    def two_steps():
        assert adapter.advance(4.0, 4.0) and adapter.advance(8.0, 4.0)
        adapter.refresh()
        return [specs[s].getter() for s in SENSOR_NAMES], [specs[f"{c}.T"].getter().copy() for c in COUPLING_COMPONENTS]

    first = two_steps()
    adapter.set_model_state(saved)
    second = two_steps()
    assert first[0] == second[0]
    assert all(np.array_equal(a, b) for a, b in zip(first[1], second[1]))
    adapter.terminate()


@pytest.mark.parametrize(("values", "message"), [
    ({"ambient_temperature": math.nan}, "input ambient_temperature = nan at t = 0.0; allowed: a finite number"),
    ({"spindle_speed": math.inf}, "input spindle_speed = inf at t = 0.0; allowed: a finite number"),
    ({"internal_cycle": True, TORQUE: -1.0},
     f"input {TORQUE}[2] = -1.0 at t = 0.0; allowed: a finite torque >= 0"),
])
def test_a_bad_input_fails_the_step_with_one_message(resources, values, message):
    """A non-finite input the step uses, or a negative curve torque in internal-cycle mode: advance
    returns False with one error message naming the input, its value and what is allowed."""
    log = []
    adapter, specs = _adapter(resources, log)
    if TORQUE in values:  # the second curve torque negative, the others 0.1 N m
        values = {**values, TORQUE: np.r_[0.1, values[TORQUE], np.full(specs[TORQUE].size - 2, 0.1)]}
    _set(specs, values)
    adapter.initialise()
    assert adapter.advance(0.0, 1.0) is False
    assert log == [(True, message)]
    adapter.terminate()


def test_a_bad_parameter_fails_initialisation(resources):
    """A parameter <= 0 raises ValueError naming it, its value and what is allowed (the front end
    refuses ExitInitializationMode with it)."""
    adapter, specs = _adapter(resources, [])
    specs["alpha_sink"].setter(-1.0)
    with pytest.raises(ValueError, match=r"^parameter alpha_sink = -1.0; allowed: a finite number > 0$"):
        adapter.initialise()
