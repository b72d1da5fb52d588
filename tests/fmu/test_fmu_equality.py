"""FMU-backed and in-process runs of the same scenario agree to 1e-9 relative."""
from __future__ import annotations

import numpy as np
import pytest
from ballscrew_rig.friction_curve import FrictionCurve

from ballscrew_cosim.coupling.fmu_sides import make_fmu_sides
from ballscrew_cosim.coupling.master import run_coupling
from ballscrew_cosim.coupling.sides import make_sides

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

REL = 1e-9


def _variant(scenario, **coupling):
    data = scenario.model_dump()
    data["coupling"].update(coupling)
    new = type(scenario).model_validate(data)
    new._base_dir = scenario._base_dir
    return new


def _run(scenario, backend, fmu_dir):
    thermal, mechanical, _ = make_fmu_sides(scenario, fmu_dir) if backend == "fmu" else make_sides(scenario, backend)
    try:
        return run_coupling(scenario, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()


def _numbers(result):
    values = []
    for lc in result.load_cases:
        for r in (lc.cold, lc.warm):
            values += [r.displacement_m, r.preload_force_N, r.nut_friction_torque_Nm]
            values += list(r.balls["max_pressure_Pa"]) + list(r.balls["normal_force_N"])
    values += [result.final_thermal_outputs[k] for k in sorted(result.final_thermal_outputs)]
    values += list(np.concatenate([result.final_coupling_temperatures[k] for k in ("spindle", "nut", "counternut")]))
    return np.array(values, dtype=float)


@pytest.mark.parametrize("coupling", [{"method": "nuh", "exchange_steps": None}, {"method": "uh", "exchange_steps": 3}])
def test_fmu_and_inprocess_agree(built_fmus, quick_scenario, coupling):
    scenario = _variant(quick_scenario, **coupling)
    fmu_dir = next(iter(built_fmus.values())).parent
    a = _run(scenario, "fmu", fmu_dir)
    b = _run(scenario, "inprocess", fmu_dir)
    x, y = _numbers(a), _numbers(b)
    assert x.shape == y.shape and np.all(np.isfinite(x))
    np.testing.assert_allclose(x, y, rtol=REL, atol=0.0)
    ta = a.recorder.timeseries_frame().to_numpy(dtype=float)
    tb = b.recorder.timeseries_frame().to_numpy(dtype=float)
    np.testing.assert_allclose(ta, tb, rtol=REL, atol=1e-12)
    assert len(a.recorder.exchanges) == scenario.exchange_steps + 1


def test_get_set_state_restores_the_thermal_fmu(built_fmus, quick_scenario):
    thermal, mechanical, _ = make_fmu_sides(quick_scenario, next(iter(built_fmus.values())).parent)
    try:
        thermal.set_inputs(FrictionCurve.measured(quick_scenario.rig_data), 293.15)
        thermal.step(0.0, 10.0)
        state = thermal.get_state()
        before = thermal.outputs()
        thermal.step(10.0, 30.0)
        assert thermal.outputs()["T1"] != before["T1"]
        thermal.set_state(state)
        assert thermal.outputs() == before
        thermal.step(10.0, 30.0)
        again = thermal.outputs()
        thermal.set_state(state)
        thermal.step(10.0, 30.0)
        assert thermal.outputs() == again  # replay is exact
    finally:
        thermal.close()
        mechanical.close()
