"""Serial calibration on the lumped stand-in: recovers known parameters; checkpoint and resume."""
import json

import numpy as np
import pytest
from ballscrew_cosim.calibration.from_file import calibrate_from_file
from ballscrew_cosim.calibration.thermal.calibrate import calibrate
from ballscrew_cosim.calibration.thermal.config import load_calibration
from ballscrew_cosim.calibration.thermal.report import read_index_table
from helpers.calibration import TRUTH, write_small_calibration

pytestmark = [pytest.mark.slow]


def test_noise_free_twin_recovers_truth_and_writes_outputs(tmp_path):
    path = write_small_calibration(tmp_path, iterations=40, names=("nut_screw_factor", "alpha_nut_screw_W_m2K"))
    result = calibrate_from_file(path, out_dir=tmp_path / "out")
    # noise-free logs from the same model: the minimum is the truth with cost 0
    for name, value in result["best_parameters"].items():
        assert value == pytest.approx(TRUTH[name], rel=0.01)
    assert result["best_cost"] < 1e-3 * result["start_cost"]
    assert result["cost_history"] == sorted(result["cost_history"], reverse=True)
    table = read_index_table(tmp_path / "out" / "index_table.csv")
    assert table[("calibrated", "500rpm", "R^2")].min() > 0.999
    for name in ("index_table.png", "cost_history.png", "temperatures_500rpm.png", "result.json"):
        assert (tmp_path / "out" / name).is_file()
    assert result["particles"] == 16 and result["evaluations"] == 16 * 40 * 2


class Stop(Exception):
    pass


def test_interrupted_run_resumes_to_the_same_result(tmp_path):
    path = write_small_calibration(tmp_path, iterations=9)
    cal = load_calibration(path)
    full = calibrate(cal, out_dir=tmp_path / "full", report_outputs=False, log=lambda s: None)

    def stop_after_4(state):
        if state.iteration == 4:
            raise Stop

    with pytest.raises(Stop):
        calibrate(cal, out_dir=tmp_path / "cut", on_iteration=stop_after_4, log=lambda s: None)
    saved = json.loads((tmp_path / "cut" / "checkpoint.json").read_text())
    assert saved["state"]["iteration"] == 4
    resumed = calibrate(cal, out_dir=tmp_path / "cut", report_outputs=False, log=lambda s: None)
    assert resumed["evaluations"] == 5 * full["particles"] * 2
    assert resumed["cost_history"] == full["cost_history"]
    assert resumed["best_parameters"] == full["best_parameters"]


def test_checkpoint_of_another_calibration_is_refused(tmp_path):
    from ballscrew_rig import UserInputError

    path = write_small_calibration(tmp_path, iterations=2)
    cal = load_calibration(path)
    calibrate(cal, out_dir=tmp_path / "o", report_outputs=False, log=lambda s: None)
    other = cal.model_copy(update={"sensors": ["T1", "T6"]})
    other._base_dir = cal.base_dir
    with pytest.raises(UserInputError, match="different calibration"):
        calibrate(other, out_dir=tmp_path / "o", report_outputs=False, log=lambda s: None)
    fresh = calibrate(other, out_dir=tmp_path / "o", resume=False, report_outputs=False, log=lambda s: None)
    assert fresh["iterations"] == 2 and np.isfinite(fresh["best_cost"])
