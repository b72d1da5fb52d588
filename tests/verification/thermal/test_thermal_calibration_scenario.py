"""Calibration and run discretise the operating cycle the same way: a calibration
evaluation of a scenario (``calibration.thermal.models.scenario_case`` + ``simulate_case``: one
``ThermalModel.simulate`` over the whole run) equals ``ballscrew run`` of the scenario (the in-process
master, which steps the same call chunk by chunk between its exchanges and records)."""
from __future__ import annotations

import numpy as np
import pytest

from ballscrew_cosim.calibration.thermal.models import scenario_case, simulate_case
from ballscrew_cosim.coupling.master import run_coupling
from ballscrew_cosim.coupling.sides import make_sides
from ballscrew_rig import UserInputError
from ballscrew_rig.units import KELVIN_OFFSET_K
from ballscrew_rig.vocabulary import SENSOR_NAMES


def _variant(scenario, section: str, **values):
    data = scenario.model_dump()
    data[section].update(values)
    new = type(scenario).model_validate(data)
    new._base_dir = scenario._base_dir
    return new


@pytest.mark.slow
def test_calibration_evaluation_of_a_scenario_equals_the_run(quick_scenario):
    """Every sensor T1..T18 at every record of scenarios/quick.yaml (5 min at 500 rpm, NUH, records
    every 5 s; initial temperature 2 K below the ambient so that the two temperatures are not
    confused), calibration against the in-process run: 1e-9 K. (UH with exchanges on the increment
    grid, in-process and FMU: tests/cosim/test_one_discretisation.py.)"""
    data = quick_scenario.model_dump()
    data["initial_temperature_degC"] = quick_scenario.ambient_degC - 2.0
    scenario = type(quick_scenario).model_validate(data)
    scenario._base_dir = quick_scenario._base_dir
    case = scenario_case(scenario)
    calibrated = simulate_case(case, scenario.thermal_parameters().model_dump())     # (records, 18) [degC]
    thermal, mechanical, _ = make_sides(scenario, "inprocess")
    try:
        rows = run_coupling(scenario, thermal, mechanical).recorder.rows
    finally:
        thermal.close()
        mechanical.close()
    run_t = np.array([r["time_s"] for r in rows])
    run = np.array([[r[s] for s in SENSOR_NAMES] for r in rows]) - KELVIN_OFFSET_K
    at = [int(np.flatnonzero(np.isclose(run_t, t, rtol=0, atol=1e-9))[0]) for t in case.times_s]
    assert len(at) == len(case.times_s) == int(scenario.duration_s / scenario.outputs.record_every_s)
    diff = np.abs(calibrated - run[at]).max()
    assert diff < 1e-9, diff
    assert np.ptp(calibrated[:, SENSOR_NAMES.index("T1")]) > 0.1     # the rig warmed: the comparison means something


@pytest.mark.parametrize("section, key, value", [("friction", "scaling", "steinert"),
                                                 ("friction", "source", "olaru")])
def test_scenario_with_friction_feedback_is_not_a_calibration_case(quick_scenario, section, key, value):
    """The heat then depends on the mechanics: refused with the key named."""
    scenario = _variant(quick_scenario, section, **{key: value})
    with pytest.raises(UserInputError, match=f"'{section}.{key}' = '{value}'"):
        scenario_case(scenario)
