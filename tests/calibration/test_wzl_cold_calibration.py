"""The calibration of the WZL rig's measured cold load test (thesis Table 10, "Cold"; test_rig.md)
and the model of the load test: the load-path force offset, the load-test position, the shipped
calibration result."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from ballscrew_cosim.calibration.mechanical.calibrate import twin_load_test
from ballscrew_cosim.calibration.mechanical.config import load_mechanical_calibration
from ballscrew_cosim.calibration.mechanical.fit import MechanicalProblem, fit
from ballscrew_cosim.calibration.mechanical.result_file import file_sha256
from ballscrew_rig import default_rig_path, load_rig

ROOT = Path(__file__).resolve().parents[2]
CALIBRATION = ROOT / "scenarios" / "calibration_wzl_cold.yaml"
SHIPPED = ROOT / "scenarios" / "calibrated" / "wzl_cold"
RIG_TEST = {1000.0: 0.56, 2000.0: 1.19, 3000.0: 1.82, 4000.0: 2.58, 5000.0: 3.14, 6000.0: 3.88}
"""test_rig.md, "The rig's cold load test" (thesis Table 10, measured, cold) [N -> um]."""


def test_the_shipped_load_test_is_the_rigs():
    data = pd.read_csv(ROOT / "scenarios" / "calibration_data" / "wzl_cold_load_test.csv")
    assert dict(zip(data["axial_load_N"], data["displacement_um"])) == RIG_TEST


def test_the_shipped_calibration_is_of_the_shipped_rig_and_test():
    """result.json names the rig file and the load test by hash: both are the shipped ones (a rig
    edit without a new calibration fails here), and the overlay carries the calibrated values."""
    result = json.loads((SHIPPED / "result.json").read_text())
    assert result["rig_sha256"] == file_sha256(default_rig_path())
    assert result["data_sha256"] == file_sha256(ROOT / "scenarios" / "calibration_data" / "wzl_cold_load_test.csv")
    overlay = yaml.safe_load((SHIPPED / "rig_overlay.yaml").read_text())["values"]
    for name, value in result["calibrated_values"].items():
        assert overlay[name]["value"] == value and overlay[name]["source"].startswith("calibrated")


@pytest.mark.slow
def test_the_shipped_calibration_meets_the_rig_within_3_percent():
    """Target of the validation: mean |deviation| of the model from the rig's cold test <= 3 % of
    the measured value, every parameter inside its bounds and determined (standard error below
    half its value), and the fit table recomputed now equals the shipped one (1e-6 um)."""
    result = json.loads((SHIPPED / "result.json").read_text())
    table = pd.read_csv(SHIPPED / "fit_table.csv")
    rel = np.abs(table["model_calibrated_um"] - table["measured_um"]) / table["measured_um"]
    assert rel.mean() <= 0.03
    cal = load_mechanical_calibration(CALIBRATION)
    for name, value in result["calibrated_values"].items():
        b = cal.parameters[name]
        assert b.lower < value < b.upper
        assert result["standard_errors"][name] < 0.5 * abs(value)
    p = MechanicalProblem.from_file(cal)
    now = p.curve_um(np.array([result["calibrated_values"][n] for n in p.names]))
    assert now == pytest.approx(table["model_calibrated_um"].to_numpy(), abs=1e-6)


@pytest.mark.slow
def test_the_offset_shifts_the_curve_by_its_compliance_times_the_offset():
    """d(F; F0) = d(F - F0; 0): the offset moves the cold curve along the load axis, by the local
    compliance times the offset (midpoint rule: d(F) - d(F; F0) = F0 d'(F - F0/2) + O(F0^3 d''');
    1e-3 relative)."""
    cal = load_mechanical_calibration(CALIBRATION)
    p = MechanicalProblem.from_file(cal)
    x = p.rig_values.copy()
    offset = 300.0
    i = p.names.index("load_test.force_offset_N")
    shifted = x.copy()
    shifted[i] = offset
    d0, d1 = p.curve_um(x), p.curve_um(shifted)
    h = 10.0
    plus = MechanicalProblem(p.names, p.targets, p.plain_rig, p.loads_N - offset / 2 + h, p.measured_um,
                             p.positions_m, p.weights, p.lower, p.upper, p.options, p.initial_K).curve_um(x)
    minus = MechanicalProblem(p.names, p.targets, p.plain_rig, p.loads_N - offset / 2 - h, p.measured_um,
                              p.positions_m, p.weights, p.lower, p.upper, p.options, p.initial_K).curve_um(x)
    compliance = (plus - minus) / (2 * h)
    assert d0 - d1 == pytest.approx(offset * compliance, rel=1e-3)


@pytest.mark.slow
def test_the_calibration_recovers_a_twin_of_the_rig_test(tmp_path):
    """A twin of the real test: the model at a known preload and offset (near the calibrated ones)
    plus 0.02 um noise, at the rig test's loads, fitted as the real test is: both values recovered
    within 3 standard errors."""
    truth = {"preload.force_N": 3400.0, "load_test.force_offset_N": 200.0}
    twin_load_test(tmp_path / "twin.csv", default_rig_path(), truth, list(RIG_TEST), noise_um=0.02, seed=5,
                   model_options={"load_steps": 5})
    doc = yaml.safe_load(CALIBRATION.read_text())
    doc["rig"] = str(default_rig_path())
    doc["load_test"]["data"] = "twin.csv"
    doc["fit"]["starts"] = 1  # the real file's other starts end at the same optimum (its result.json)
    (tmp_path / "twin.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    cal = load_mechanical_calibration(tmp_path / "twin.yaml")
    p = MechanicalProblem.from_file(cal)
    f = fit(p, cal.fit, log=lambda _: None)
    for name, value, se in zip(p.names, f.values, f.ident.standard_errors):
        assert abs(value - truth[name]) < 3 * se, (name, value, truth[name], se)


def test_the_load_test_is_where_the_nut_is_parked():
    """Rows without nut_position_m are solved where the nut is parked before a run: the rig's
    parking position, the start of a default pendulum cycle (the scenario's rule)."""
    from ballscrew_cosim.scenario import load_scenario

    p = MechanicalProblem.from_file(load_mechanical_calibration(CALIBRATION))
    rig = load_rig(default_rig_path())
    reference = load_scenario(ROOT / "scenarios" / "wzl_500rpm_nuh.yaml")
    assert np.all(p.positions_m == rig.parking_position_m())
    assert reference.cycle().nut_position(0.0) == pytest.approx(rig.parking_position_m(), abs=1e-12)
