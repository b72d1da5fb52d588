"""Mechanical calibration stage: rig overlay, load-test checks, bad input (one message
each), and a 2-parameter twin experiment (recovered values within 3 standard errors)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from ballscrew_cosim.calibration.mechanical.calibrate import twin_load_test
from ballscrew_cosim.calibration.mechanical.config import (
    load_mechanical_calibration,
    read_load_test,
)
from ballscrew_rig import UserInputError, default_rig_path, load_rig

LOADS = [-3000.0, -1000.0, 1000.0, 3000.0, 5000.0, 7000.0]
TRUTH = {"preload.force_N": 2900.0, "nuts.test_nut.contact_angle_deg": 47.0}


def _write(tmp: Path, parameters=None, csv_text: str | None = None, **extra) -> Path:
    data = tmp / "load.csv"
    if csv_text is not None:
        data.write_text(csv_text)
    elif not data.exists():
        data.write_text("axial_load_N,displacement_um\n" + "".join(f"{f},{f * 8e-4}\n" for f in LOADS))
    doc = {"stage": "mechanical", "name": "mech", "rig": str(default_rig_path()),
           "parameters": parameters or {"preload.force_N": {"lower": 1500.0, "upper": 4000.0},
                                        "nuts.test_nut.contact_angle_deg": {"lower": 40.0, "upper": 50.0}},
           "load_test": {"data": "load.csv"}, "fit": {"starts": 2, "tolerance": 1e-8},
           "model_options": {"load_steps": 2}, **extra}
    path = tmp / "mech.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_overlay_replaces_values_and_sources(tmp_path):
    ov = tmp_path / "ov.yaml"
    ov.write_text("overlay: {data: x.csv}\nvalues:\n  preload.force_N: {value: 3100.0, source: 'calibrated: x.csv'}\n"
                  "  preload.spacer_stiffness_N_m: {value: 2.0e+10, source: 'calibrated: x.csv'}\n")
    rig = load_rig(default_rig_path(), overlay=ov)
    assert rig.preload.force_N == 3100.0 and rig.preload.spacer_stiffness_N_m == 2e10
    assert rig.sources["preload.force_N"] == "calibrated: x.csv"
    from ballscrew_rig.overlay import write_rig_with_overlay
    merged = load_rig(write_rig_with_overlay(default_rig_path(), ov, tmp_path / "merged.yaml"))
    assert merged.preload.force_N == 3100.0 and merged.sources["preload.force_N"] == "calibrated: x.csv"
    ov.write_text("values:\n  preload.forse_N: {value: 3100.0, source: 'calibrated'}\n")
    with pytest.raises(UserInputError, match="Did you mean 'preload.force_N'"):
        load_rig(default_rig_path(), overlay=ov)
    ov.write_text("values:\n  nuts.test_nut.turns: {value: 4.5, source: 'calibrated'}\n")
    with pytest.raises(UserInputError, match="integer"):
        load_rig(default_rig_path(), overlay=ov)


def test_load_test_errors_name_file_column_and_line(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("axial_load_N,displacement_um\n100,0.1\n200,abc\n")
    with pytest.raises(UserInputError, match=r"t\.csv.*column 'displacement_um'.*line\(s\) 3"):
        read_load_test(p)
    p.write_text("axial_load_N,disp_um\n100,0.1\n")
    with pytest.raises(UserInputError, match="missing column.*displacement_um"):
        read_load_test(p)
    p.write_text("axial_load_N,displacement_um,weight\n100,0.1,1\n200,0.2,0\n")
    with pytest.raises(UserInputError, match="column 'weight'.*line\\(s\\) 3"):
        read_load_test(p)


@pytest.mark.parametrize("case, pattern", [
    ("few_points", r"2 point\(s\) for 2 parameter\(s\); allowed: at least 3"),
    ("not_mechanical", r"materials\.steel\.conductivity_W_mK', which is not a mechanical rig value"),
    ("bounds", r"spans 3000.0..4000.0, but the rig value is 2500.0"),
    ("unknown", r"Did you mean 'preload\.force_N'"),
])
def test_bad_input_one_message(tmp_path, case, pattern):
    params = {"preload.force_N": {"lower": 1500.0, "upper": 4000.0},
              "nuts.test_nut.contact_angle_deg": {"lower": 40.0, "upper": 50.0}}
    csv = None
    if case == "few_points":
        csv = "axial_load_N,displacement_um\n1000,0.8\n2000,1.6\n"
    elif case == "not_mechanical":
        params = {"materials.steel.conductivity_W_mK": {"lower": 30.0, "upper": 50.0}}
    elif case == "bounds":
        params = {"preload.force_N": {"lower": 3000.0, "upper": 4000.0}}
    elif case == "unknown":
        params = {"preload.forse_N": {"lower": 1500.0, "upper": 4000.0}}
    path = _write(tmp_path, params, csv)
    with pytest.raises(UserInputError, match=pattern):
        load_mechanical_calibration(path)


@pytest.mark.slow
@pytest.mark.subprocess
def test_lift_off_exits_2_through_the_cli(tmp_path):
    path = _write(tmp_path, csv_text="axial_load_N,displacement_um\n1000,0.8\n5000,3.9\n12000,9.0\n")
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", "calibrate", str(path), "--out", str(tmp_path / "o")],
                       check=False, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "line(s) 4" in r.stderr and "lift off" in r.stderr and "12000 N" in r.stderr


@pytest.mark.slow
@pytest.mark.subprocess
def test_twin_recovers_values_within_predicted_tolerance(tmp_path):
    truth = dict(TRUTH, **{"nuts.counter_nut.contact_angle_deg": TRUTH["nuts.test_nut.contact_angle_deg"]})
    twin_load_test(tmp_path / "load.csv", default_rig_path(), truth, LOADS, noise_um=0.02, seed=3,
                   model_options={"load_steps": 2})
    path = _write(tmp_path)
    # through the CLI (stage: mechanical -> calibration.mechanical; the CLI sets single-threaded BLAS, which keeps
    # this test at ~5 s when other processes load the machine)
    r = subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", "calibrate", str(path), "--out",
                        str(tmp_path / "out")], check=False, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    r = json.loads((tmp_path / "out" / "result.json").read_text())
    r["rig_overlay"] = str(tmp_path / "out" / "rig_overlay.yaml")
    for name, true in TRUTH.items():
        se = r["standard_errors"][name]
        assert np.isfinite(se) and se > 0
        assert abs(r["calibrated_values"][name] - true) < 3 * se, (name, r["calibrated_values"][name], se)
    assert r["rms_residual_um"] < 0.04
    assert len(r["singular_values_um_per_100pct"]) == 2
    assert "cannot separate preload.force_N from nuts.test_nut.contact_angle_deg" in r["identifiability"]
    assert [{p["a"], p["b"]} for p in r["not_separable"]] == [set(TRUTH)]
    rig = load_rig(default_rig_path(), overlay=r["rig_overlay"])
    assert rig.preload.force_N == pytest.approx(r["calibrated_values"]["preload.force_N"])
    assert rig.nuts.counter_nut.contact_angle_deg == rig.nuts.test_nut.contact_angle_deg
    assert rig.sources["preload.force_N"].startswith("calibrated: load.csv, ")


BAND_SCRIPT = """
import json, numpy as np
from ballscrew_mechanical import MechanicalOptions
from ballscrew_rig import default_rig_path
from ballscrew_rig.rig import strip_sources
from ballscrew_rig.safe_yaml import load_yaml_mapping
from ballscrew_cosim.calibration.mechanical.fit import MechanicalProblem
from ballscrew_cosim.calibration.mechanical.prediction_band import monte_carlo_band, propagate_band, warm_outputs
plain, _ = strip_sources(load_yaml_mapping(default_rig_path(), "rig"))
names = ["preload.force_N", "nuts.test_nut.contact_angle_deg"]
targets = {names[0]: [names[0]], names[1]: [names[1], "nuts.counter_nut.contact_angle_deg"]}
p = MechanicalProblem(names, targets, plain, np.array([1000.0]), np.zeros(1), np.full(1, np.nan), np.ones(1),
                      np.array([1500.0, 40.0]), np.array([4000.0, 50.0]), MechanicalOptions(load_steps=2))
x = np.array([2900.0, 47.0])
se, rho = np.array([150.0, 0.8]), -0.9           # about the twin's covariance
cov = np.outer(se, se) * np.array([[1.0, rho], [rho, 1.0]])
out = warm_outputs({"spindle": 303.15, "nut": 308.15, "counternut": 306.15}, [4000.0])
band = propagate_band(p, x, cov, out)
mean, sd = monte_carlo_band(p, x, cov, out, samples=30, seed=1)
lo, hi = band.bounds(2.0)
print(json.dumps({"mean": band.mean.tolist(), "sigma": band.sigma.tolist(), "mc_mean": mean.tolist(),
                  "mc_sd": sd.tolist(), "lo": lo.tolist(), "hi": hi.tolist()}))
"""


@pytest.mark.slow
@pytest.mark.subprocess
def test_linearised_band_matches_monte_carlo():
    """Warm displacement and preload at 4 kN: linearised +-sigma against 30 Monte Carlo samples
    (in a single-threaded-BLAS subprocess: 2 s instead of 10-30 s on a loaded machine)."""
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", BAND_SCRIPT], check=False, capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    b = {k: np.array(v) for k, v in json.loads(r.stdout.splitlines()[-1]).items()}
    assert np.all(b["sigma"] > 0)
    np.testing.assert_allclose(b["mc_sd"], b["sigma"], rtol=0.35)
    assert np.all(np.abs(b["mc_mean"] - b["mean"]) < 2 * b["sigma"])
    assert np.all(b["lo"] < b["mean"]) and np.all(b["mean"] < b["hi"])


@pytest.mark.slow
def test_weights_and_nut_positions_enter_the_residuals(tmp_path):
    from ballscrew_cosim.calibration.mechanical.fit import MechanicalProblem

    csv = "axial_load_N,displacement_um,nut_position_m,weight\n1000,0.8,0.6,4\n1000,0.8,0.9,1\n2000,1.6,0.9,1\n"
    cal = load_mechanical_calibration(_write(tmp_path, {"preload.force_N": {"lower": 1500.0, "upper": 4000.0}}, csv))
    p = MechanicalProblem.from_file(cal)
    d = p.curve_um(p.rig_values)
    np.testing.assert_allclose(p.residuals(p.rig_values), [2 * (d[0] - 0.8), d[1] - 0.8, d[2] - 1.6])
    assert d[0] != pytest.approx(d[1], abs=1e-6)     # the nut position changes the spindle under the nut
