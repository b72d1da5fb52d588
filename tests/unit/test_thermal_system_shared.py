"""The parts of a model build shared between parameter sets (``ballscrew_thermal.system._shared``).

Reference: the same build with nothing shared (the cache emptied before it). What is shared (the
reference convection, the reordered PIN and convection operators) depends only on the rig, the
initial temperature and the node order, so two parameter sets must get the very same arrays, a
build without the cache must give them bit for bit, and a run of the model must give the same
temperatures bit for bit (the compiled loop sums the PIN means in the operators' order: any change
of that order would show in the last bits).
"""
from __future__ import annotations

import numpy as np
import pytest
from ballscrew_rig import PendulumCycle, default_rig_path, load_rig
from ballscrew_thermal import ThermalModel
from ballscrew_thermal import system as thermal_system

RPM = 2.0 * np.pi / 60.0


@pytest.fixture(scope="module")
def rig():
    return load_rig(default_rig_path())


def _model(rig, scale: float, t0_K: float = 293.15) -> ThermalModel:
    params = rig.thermal_parameters.calibrated.model_copy(
        update={"alpha_nut_socket_W_m2K": rig.thermal_parameters.calibrated.alpha_nut_socket_W_m2K * scale,
                "internal_conduction": rig.thermal_parameters.calibrated.internal_conduction * scale})
    return ThermalModel(rig, params, time_increment_s=6.0, initial_temperature_K=t0_K)


def _run(model: ThermalModel, rig) -> np.ndarray:
    cycle = PendulumCycle(0.5, 500 * RPM, 3000 * RPM, 0.5, rig.nut_center_range_m()[0], rig.spindle.thread.lead_m)
    frame = model.simulate(cycle, 600.0, 0.4, 293.15, 60.0)
    return frame.drop(columns=[c for c in frame.columns if frame[c].dtype == object]).to_numpy(dtype=float)


def _operators(system) -> list[np.ndarray]:
    c = system.convection
    return [*system.operators, system.pins.data, system.pins.indices, system.pins_T.data, c.weights.data,
            c.weights.indices, c.nodal_ref, c.h_ref]


def test_parameter_sets_share_the_operators_and_a_fresh_build_gives_their_bits(rig):
    first, second = _model(rig, 1.0), _model(rig, 1.7)
    assert np.array_equal(first.system.perm, second.system.perm)       # the order is the pattern's
    assert all(a is b for a, b in zip(_operators(first.system), _operators(second.system)))
    shared_run = _run(_model(rig, 1.7), rig)
    thermal_system._SHARED.clear()
    fresh = _model(rig, 1.7)
    assert not any(a is b for a, b in zip(_operators(fresh.system), _operators(second.system)))
    for a, b in zip(_operators(fresh.system), _operators(second.system)):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    thermal_system._SHARED.clear()
    np.testing.assert_array_equal(shared_run, _run(_model(rig, 1.7), rig))


def test_another_initial_temperature_builds_its_own(rig):
    warm, cold = _model(rig, 1.0, 303.15), _model(rig, 1.0, 293.15)
    assert warm.system.convection.nodal_ref is not cold.system.convection.nodal_ref
    thermal_system._SHARED.clear()
    fresh = _model(rig, 1.0, 303.15)
    assert np.array_equal(fresh.system.convection.nodal_ref, warm.system.convection.nodal_ref)
    assert not np.array_equal(warm.system.convection.nodal_ref, cold.system.convection.nodal_ref)
