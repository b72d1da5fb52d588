"""The plans of short windows sliced from a horizon (ballscrew_thermal.window_plans) against the plan
of each window made on its own (cycle_plan.build_plan, the definition)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from ballscrew_rig import PendulumCycle, default_rig_path, load_rig
from ballscrew_rig.friction_curve import FrictionCurve, friction_curve_speeds_rad_s
from ballscrew_rig.vocabulary import SENSOR_NAMES
from ballscrew_thermal import ThermalModel, window_plans
from ballscrew_thermal.cycle_plan import build_plan
from ballscrew_thermal.simulate import nut_torque_function

RPM = 2 * math.pi / 60


@pytest.fixture(scope="module")
def rig():
    return load_rig(default_rig_path())


def cycle_of(rig) -> PendulumCycle:
    """500 mm stroke at 500 rpm, 0.5 s dwell, ramps of 1/6 s (3000 rpm/s): knots off any grid."""
    return PendulumCycle(0.5, 500 * RPM, 3000 * RPM, 0.5, rig.nut_center_range_m()[0], rig.spindle.thread.lead_m)


def stribeck(rig, scale: float = 1.0) -> FrictionCurve:
    w = friction_curve_speeds_rad_s(rig)
    return FrictionCurve(w, scale * (0.25 + 0.35 * np.exp(-w / 8.0) + 0.02 * w ** 0.7))


def _arrays(plan, params) -> dict[str, np.ndarray]:
    return {"dts": plan.dts, "mean_speed": plan.mean_speed, "speed": plan.speed, "position": plan.position,
            "path": plan.path.rows, "speed_samples": plan.speed_samples, "speed_power": plan.speed_factors[0],
            "moving": plan.speed_factors[1], "sources_W": plan.heat.sources_W(params)}


@pytest.mark.parametrize("increment_s", [1.0, 0.3])
def test_every_short_window_equals_its_own_plan(rig, increment_s):
    """Windows of 1, 2, 5, 16, 60 and SHORT_WINDOW_INCREMENTS increments at the start, inside and near the end of a horizon,
    across ramps, cruises and dwells, with a torque that differs per window: every array of the plan
    and the three sources equal to 1e-13 relative (the two time grids differ by round-off where the
    times are not whole multiples of h; bit for bit where they are, h = 1 s: asserted exactly)."""
    model = ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=increment_s)
    system, cycle = model.stepper.system, cycle_of(rig)
    window_plans._HORIZONS.clear()
    start = 3.0 * increment_s
    checked = 0
    for k, (j, n) in enumerate([(0, 1), (1, 2), (3, 5), (40, 16), (window_plans.MAX_HORIZON_INCREMENTS - 1, 1),
                                (5, 60), (7, window_plans.SHORT_WINDOW_INCREMENTS)]):
        offset, duration = start + j * increment_s, n * increment_s
        torque_at, breaks = nut_torque_function(stribeck(rig, 1.0 + 0.1 * k))
        sliced = window_plans.window_plan(system, cycle, duration, offset, torque_at, breaks)
        own = build_plan(system, cycle, duration, offset, torque_at, breaks)
        assert sliced is not None
        for name, expected in _arrays(own, system.params).items():
            got = _arrays(sliced, system.params)[name]
            assert got.shape == expected.shape, name
            if increment_s == 1.0:
                np.testing.assert_array_equal(got, expected, err_msg=name)
            else:
                np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-300, err_msg=name)
        checked += 1
    assert checked == 7


def test_windows_off_the_grid_or_long_are_planned_on_their_own(rig):
    """A window that starts or ends off the horizon's grid, or is longer than SHORT_WINDOW_INCREMENTS,
    gets None (the caller plans it on its own); one before the horizon's start gets a new horizon."""
    model = ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=1.0)
    system, cycle = model.stepper.system, cycle_of(rig)
    torque_at, breaks = nut_torque_function(stribeck(rig))
    window_plans._HORIZONS.clear()
    assert window_plans.window_plan(system, cycle, 1.0, 10.0, torque_at, breaks) is not None
    assert window_plans.window_plan(system, cycle, 1.5, 11.0, torque_at, breaks) is None        # not whole increments
    long = float(window_plans.SHORT_WINDOW_INCREMENTS + 1)
    assert window_plans.window_plan(system, cycle, long, 11.0, torque_at, breaks) is None       # long
    horizon = next(iter(window_plans._HORIZONS.values()))[1]
    assert horizon.position_of(11.5, 1.0) is None                                             # off the grid
    assert horizon.position_of(11.0, 1.0) == (1, 1)
    back = window_plans.window_plan(system, cycle, 1.0, 5.0, torque_at, breaks)             # a rollback
    np.testing.assert_array_equal(back.position, build_plan(system, cycle, 1.0, 5.0, torque_at, breaks).position)
    assert next(reversed(window_plans._HORIZONS.values()))[1].start_s == 5.0


def test_advance_is_simulate_without_the_table_bit_for_bit(rig):
    """``advance`` step by step (1 s windows, 120 s across ramps, dwells and convection refreshes)
    leaves the state of ``simulate`` step by step with ``record_every_s`` = the step: every node
    temperature, energy account and output the same to the bit; and the last row of ``simulate``'s
    table is the outputs of that state."""
    cycle, curve = cycle_of(rig), stribeck(rig)
    kw = {"time_increment_s": 1.0, "convection_update_interval_s": 30.0}
    tabled = ThermalModel(rig, rig.thermal_parameters.calibrated, **kw)
    lean = ThermalModel(rig, rig.thermal_parameters.calibrated, **kw)
    for t in range(120):
        row = tabled.simulate(cycle, 1.0, curve, 293.15, record_every_s=1.0, cycle_time_offset_s=float(t)).iloc[-1]
        lean.advance(cycle, 1.0, curve, 293.15, cycle_time_offset_s=float(t))
    np.testing.assert_array_equal(lean.state.temperatures_K, tabled.state.temperatures_K)
    assert lean.outputs() == tabled.outputs()
    assert lean.state.time_s == tabled.state.time_s == 120.0
    for key in ("heat_in_J", "heat_out_J", *SENSOR_NAMES):
        assert row[key] == tabled.outputs()[key], key
    assert tabled.outputs()["heat_in_J"] > 0 and max(tabled.outputs()[s] for s in SENSOR_NAMES) > 293.15


def test_horizons_grow_along_a_run_and_start_short_elsewhere(rig, monkeypatch):
    """Sequential one-increment windows over 200 s get horizons of 32, 64, 128 increments (each
    made where the last one ends, twice as long, up to MAX_HORIZON_INCREMENTS); a window elsewhere
    (a jump back, as after a rollback) starts a short one again. The builds cover at most twice the
    increments the windows use."""
    model = ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=1.0)
    system, cycle = model.stepper.system, cycle_of(rig)
    torque_at, breaks = nut_torque_function(stribeck(rig))
    window_plans._HORIZONS.clear()
    built = []
    real = window_plans.Horizon.build.__func__

    def build(cls, system, cycle, start_s, breaks, increments):
        built.append((start_s, increments))
        return real(cls, system, cycle, start_s, breaks, increments)

    monkeypatch.setattr(window_plans.Horizon, "build", classmethod(build))
    for t in range(200):
        assert window_plans.window_plan(system, cycle, 1.0, float(t), torque_at, breaks) is not None
    assert built == [(0.0, 32), (32.0, 64), (96.0, 128)]
    assert sum(n for _, n in built) <= 2 * 200
    window_plans.window_plan(system, cycle, 1.0, 50.0, torque_at, breaks)
    assert built[-1] == (50.0, window_plans.FIRST_HORIZON_INCREMENTS)
