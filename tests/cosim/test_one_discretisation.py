"""One discretisation of the operating cycle: a calibration evaluation of an
experiment (``calibration.thermal.models.scenario_case`` + ``simulate_case``: one ``ThermalModel.simulate``
over the whole duration with the calibration's own friction torque) equals ``ballscrew run`` of the same experiment
as a scenario, which steps the thermal side chunk by chunk (exchange intervals, record intervals),
in-process and through the thermal FMU's internal-cycle mode.

Tolerance 1e-9 K on every compared sensor at every compared instant (the required agreement): the two
paths take the same increments (exchange and record times on the increment grid) and differ only in
the round-off of the cycle times t_offset + k dt against k dt. The run's rows are taken from its
recorder (what ``ballscrew run`` writes to timeseries.csv, which rounds to 10 digits, 1e-8 K).
"""
from __future__ import annotations

import numpy as np
import pytest
from helpers import ROOT

from ballscrew_cosim.calibration.thermal.config import load_calibration
from ballscrew_cosim.calibration.thermal.models import scenario_case, simulate_case
from ballscrew_cosim.coupling.master import run_coupling
from ballscrew_cosim.coupling.sides import FMU, INPROCESS, make_sides
from ballscrew_cosim.scenario import Scenario, load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.fmu]


@pytest.fixture(scope="module")
def experiment():
    """The 500 rpm experiment of scenarios/calibration_nuts.yaml, 20 minutes of it, and the
    scenario of the same experiment (UH with 4 exchanges of 300 s, records every 60 s)."""
    cal = load_calibration(ROOT / "scenarios" / "calibration_nuts.yaml", check_logs=False)
    e = next(x for x in cal.experiments if x.name == "500rpm")
    base = load_scenario(ROOT / "scenarios" / "quick.yaml")
    data = base.model_dump()
    data.update(duration_s=1200.0, operating_cycle=e.operating_cycle.model_dump(),
                thermal={"time_increment_s": e.time_increment_s, "parameters": "calibrated"},
                coupling={"method": "uh", "exchange_steps": 4}, outputs={"record_every_s": 60.0, "plots": False})
    scenario = Scenario.model_validate(data)
    scenario._base_dir = base._base_dir
    case = scenario_case(scenario, cal.model, tuple(cal.sensors))  # the calibration's experiment of the scenario
    calibrated = simulate_case(case, scenario.thermal_parameters().model_dump())
    return scenario, case, calibrated


@pytest.mark.parametrize("backend", [INPROCESS, FMU])
def test_calibration_evaluation_equals_ballscrew_run(experiment, backend, request):
    if backend == FMU:
        request.getfixturevalue("built_fmus")
    scenario, case, calibrated = experiment
    thermal, mechanical, _ = make_sides(scenario, backend)
    try:
        result = run_coupling(scenario, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()
    ts = result.recorder.timeseries_frame()
    rows = ts.set_index("time_s").loc[case.times_s]
    assert len(rows) == 20
    ran = np.column_stack([rows[f"{s}_degC"].to_numpy() for s in case.sensors])
    assert np.max(np.abs(ran - calibrated)) <= 1e-9, np.max(np.abs(ran - calibrated))
