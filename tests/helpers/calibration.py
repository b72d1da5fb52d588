"""Small calibrations on the lumped stand-in model (:mod:`helpers.lumped_model`), for machinery tests.

The logs are made by the same stand-in with known parameters, so the true minimum is known.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from ballscrew_rig import default_rig_path

RIG = default_rig_path()
LUMPED_MODEL = "helpers.lumped_model:LumpedTestModel"
"""The ``model`` key of these calibration files."""

TRUTH = {"nut_screw_factor": 1.2298, "alpha_nut_screw_W_m2K": 40.0, "alpha_nut_socket_W_m2K": 400.0}
"""Thesis Table 7 values of the three parameters the small calibrations search."""


def write_small_calibration(folder: Path, *, iterations: int = 8, time_increment_s: float = 30.0,
                            duration_s: float = 3600.0, noise_K: float = 0.0, drift_K: float = 0.0,
                            offset_K: float = 0.0, seed: int = 3, executor: str = "serial",
                            names: tuple[str, ...] = tuple(TRUTH)) -> Path:
    """Write a lumped-model calibration file and its twin logs into ``folder``; return the file."""
    from ballscrew_cosim.calibration.thermal.config import load_calibration
    from ballscrew_cosim.calibration.thermal.twin import TwinDisturbance, make_twin_logs

    bounds = {"nut_screw_factor": {"lower": 0.5, "upper": 2.5},
              "alpha_nut_screw_W_m2K": {"lower": 10.0, "upper": 3000.0, "scale": "log"},
              "alpha_nut_socket_W_m2K": {"lower": 50.0, "upper": 5000.0, "scale": "log"}}
    doc = {
        "name": "small", "rig": str(RIG), "model": LUMPED_MODEL, "base_parameters": "calibrated",
        "start": "literature", "parameters": {n: bounds[n] for n in names},
        "sensors": ["T1", "T6", "T9", "T17"],
        "experiments": [
            {"name": "500rpm", "log": "logs/twin_500rpm.csv", "time_increment_s": time_increment_s,
             "operating_cycle": {"travel_length_mm": 500, "max_speed_rpm": 500}},
            {"name": "1000rpm", "log": "logs/twin_1000rpm.csv", "time_increment_s": time_increment_s,
             "operating_cycle": {"travel_length_mm": 500, "max_speed_rpm": 1000}}],
        "pso": {"seed": seed, "iterations": iterations},
        "dask": {"executor": executor, "workers": 2},
    }
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "small.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    cal = load_calibration(path, check_logs=False)
    truth = np.array([TRUTH[n] for n in names])
    make_twin_logs(cal, truth, folder / "logs", duration_s=duration_s,
                   disturbance=TwinDisturbance(noise_K=noise_K, drift_K=drift_K, offset_K=offset_K,
                                               sample_s=time_increment_s, seed=1))
    return path
