"""Rollback needs state: both sides get and set (and the FMUs serialise) their whole
state, and a restored state reproduces the next step bit for bit, through FMPy and in-process.

Tolerance: none (``==`` on the float arrays): a restore must give the identical next step, since the
iterative and adaptive algorithms compare repeated intervals against each other.
"""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description

from ballscrew_cosim.coupling.protocol import COUPLING_COMPONENTS
from ballscrew_rig import default_rig_path, load_rig
from ballscrew_rig.friction_curve import FrictionCurve, friction_curve_speeds_rad_s
from ballscrew_cosim.coupling.sides import make_sides
from ballscrew_cosim.coupling.fmu_sides import make_fmu_sides

pytestmark = [pytest.mark.slow, pytest.mark.fmu]


def _sides(scenario, backend, fmu_dir):
    return make_fmu_sides(scenario, fmu_dir) if backend == "fmu" else make_sides(scenario, backend)[:2] + ({},)


def _interval(thermal, mechanical, t0, torque, position):
    """Ten thermal increments along the scenario's cycle with a flat torque curve, then one
    mechanical solve at the new temperatures."""
    speeds = friction_curve_speeds_rad_s(load_rig(default_rig_path()))
    thermal.set_inputs(FrictionCurve(speeds, np.full(len(speeds), torque)), 293.15)
    for i in range(10):
        thermal.step(t0 + i, 1.0)
    temps = thermal.coupling_temperatures()
    mechanical.set_inputs(temps, 0.0, 104.7, position, 293.15)
    res = mechanical.solve(balls=False)
    flat = np.concatenate([temps[k] for k in COUPLING_COMPONENTS])
    out = thermal.outputs()
    return np.concatenate([flat, [out[k] for k in sorted(out)],
                           [res.displacement_m, res.preload_force_N, res.nut_friction_torque_Nm, res.iterations]])


@pytest.mark.parametrize("backend", ["fmu", "inprocess"])
def test_restored_state_reproduces_the_next_interval_bit_for_bit(built_fmus, quick_scenario, backend):
    thermal, mechanical, _ = _sides(quick_scenario, backend, next(iter(built_fmus.values())).parent)
    try:
        position = quick_scenario.cycle().nut_position(0.0)
        _interval(thermal, mechanical, 0.0, 0.3, position)            # warm both sides up first
        saved = thermal.get_state(), mechanical.get_state()
        first = _interval(thermal, mechanical, 10.0, 0.4, position + 0.01)
        other = _interval(thermal, mechanical, 20.0, 0.9, position + 0.02)  # move on, with another torque
        thermal.set_state(saved[0])
        mechanical.set_state(saved[1])
        again = _interval(thermal, mechanical, 10.0, 0.4, position + 0.01)
        thermal.set_state(saved[0])                                     # a state restores more than once
        mechanical.set_state(saved[1])
        third = _interval(thermal, mechanical, 10.0, 0.4, position + 0.01)
        assert not np.array_equal(first, other)
        assert np.array_equal(first, again)
        assert np.array_equal(first, third)
        thermal.release_state(saved[0])
        mechanical.release_state(saved[1])
    finally:
        thermal.close()
        mechanical.close()


def test_fmus_declare_and_serialise_their_state(built_fmus, quick_scenario):
    """canGetAndSetFMUstate and canSerializeFMUstate declared; a serialised, deserialised state
    (fmi2SerializeFMUstate / fmi2DeSerializeFMUstate through FMPy) restores bit for bit."""
    for path in built_fmus.values():
        cs = read_model_description(str(path)).coSimulation
        assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate, path.name
    thermal, mechanical, _ = make_fmu_sides(quick_scenario, next(iter(built_fmus.values())).parent)
    try:
        position = quick_scenario.cycle().nut_position(0.0)
        _interval(thermal, mechanical, 0.0, 0.3, position)
        blobs = []
        for side in (thermal, mechanical):
            state = side.instance.get_state()
            blobs.append(side.instance.serialize_state(state))
            side.instance.free_state(state)
        assert all(b.startswith(b"BallScrew") for b in blobs)
        first = _interval(thermal, mechanical, 10.0, 0.4, position + 0.01)
        _interval(thermal, mechanical, 20.0, 0.9, position + 0.02)
        for side, blob in zip((thermal, mechanical), blobs):
            state = side.instance.deserialize_state(blob)
            side.instance.set_state(state)
            side.instance.free_state(state)
        again = _interval(thermal, mechanical, 10.0, 0.4, position + 0.01)
        assert np.array_equal(first, again)
    finally:
        thermal.close()
        mechanical.close()
