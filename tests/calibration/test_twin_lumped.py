"""Twin experiment on the lumped stand-in: noisy, drifting, offset logs; recovery within the
tolerance that the identifiability analysis derives from the data (|drift bias| + 3 sigma)."""
import numpy as np
from ballscrew_cosim.calibration.thermal.calibrate import build_problem, calibrate
from ballscrew_cosim.calibration.thermal.config import load_calibration
from ballscrew_cosim.calibration.thermal.twin import identifiability
from helpers.calibration import TRUTH, write_small_calibration

import pytest

pytestmark = [pytest.mark.slow]


def test_noisy_twin_recovers_within_identifiability_tolerance(tmp_path):
    path = write_small_calibration(tmp_path, iterations=30, time_increment_s=30.0, duration_s=10800.0,
                                   noise_K=0.1, drift_K=0.3, offset_K=0.3)
    cal = load_calibration(path)
    result = calibrate(cal, out_dir=tmp_path / "out", report_outputs=False, log=lambda s: None)
    problem = build_problem(cal)
    truth = np.array([TRUTH[n] for n in cal.names])
    drift = [np.broadcast_to((0.3 * c.times_s / 10800.0)[:, None], t.shape) for c, t in
             zip(problem.cases, problem.targets)]
    ident = identifiability(problem, truth, drift=drift, offset_samples=1)
    best = np.array([result["best_parameters"][n] for n in cal.names])
    rel = np.abs(best / truth - 1.0)
    assert np.all(rel <= np.array(ident["tolerance_rel"])), (rel, ident["tolerance_rel"])
    # the three parameters are identifiable here: tolerances of at most 25 %
    assert max(ident["tolerance_rel"]) < 0.25
