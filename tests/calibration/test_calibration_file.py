"""Calibration files are validated like scenarios: one clear message, exit code 2."""
from pathlib import Path

import pytest
import yaml
from ballscrew_cosim.calibration.thermal.config import load_calibration
from ballscrew_rig import UserInputError

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name, dims", [("calibration_bearings.yaml", 5), ("calibration_nuts.yaml", 6)])
def test_shipped_stage_files_validate(name, dims):
    cal = load_calibration(ROOT / "scenarios" / name, check_logs=False)
    assert len(cal.names) == dims
    assert {e.time_increment_s for e in cal.experiments} == ({10.0} if "bearings" in name else {6.0, 4.0})


def test_tied_alpha_bearings_sets_both(small_calibration):
    cal = load_calibration(ROOT / "scenarios" / "calibration_bearings.yaml", check_logs=False)
    full = cal.full_parameters([1.5, 0.9, 1.8, 2286.0, 323.0])
    assert full["alpha_bearings_spindle_W_m2K"] == full["alpha_bearings_supports_W_m2K"] == 2286.0


def _bad(tmp_path, small_calibration, edit):
    doc = yaml.safe_load(small_calibration.read_text())
    edit(doc)
    p = small_calibration.parent / "bad.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_unknown_key_message_and_exit_code_2(tmp_path, small_calibration, capsys):
    p = _bad(tmp_path, small_calibration, lambda d: d["pso"].update({"iteratons": 5}))
    with pytest.raises(UserInputError, match="unknown key 'pso.iteratons'. Did you mean 'iterations'"):
        load_calibration(p)
    from ballscrew_cosim.cli import main
    assert main(["calibrate", str(p)]) == 2
    assert "iteratons" in capsys.readouterr().err


def test_bounds_must_hold_start_value(tmp_path, small_calibration):
    p = _bad(tmp_path, small_calibration,
             lambda d: d["parameters"]["nut_screw_factor"].update({"lower": 1.5}))
    with pytest.raises(UserInputError, match="parameters.nut_screw_factor"):
        load_calibration(p)


def test_missing_log_is_named(tmp_path, small_calibration):
    p = _bad(tmp_path, small_calibration, lambda d: d["experiments"][0].update({"log": "nope.csv"}))
    with pytest.raises(UserInputError, match=r"experiments\[0\].log"):
        load_calibration(p)


def test_cli_calibrate_runs_and_writes_result(tmp_path, capsys):
    import json

    from ballscrew_cosim.cli import main
    from helpers.calibration import write_small_calibration

    path = write_small_calibration(tmp_path, iterations=2)
    out = tmp_path / "cli_out"
    assert main(["calibrate", str(path), "--out", str(out)]) == 0
    result = json.loads((out / "result.json").read_text())
    assert result["iterations"] == 2 and result["particles"] == 17      # Eq. 51: ceil(10 + 4 sqrt(3)) = ceil(16.93)
    assert len(result["cost_history"]) == 2
    assert "performance indices" in capsys.readouterr().out
