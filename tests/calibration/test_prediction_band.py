"""`ballscrew run --calibration-result` -> +/- 2 sigma bands of displacement and preload.

A 2-parameter twin calibration (preload, contact angle; the 4-parameter file in scenarios/ does not
determine its parameters: standard errors of 130-2500 %, so its band is flagged, not tested here),
then scenarios/quick.yaml with the calibration's rig overlay, through the CLI in single-threaded-BLAS
subprocesses.
"""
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
from ballscrew_rig import default_rig_path

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

ROOT = Path(__file__).resolve().parents[2]
LOADS = [-4000.0, -2000.0, 1000.0, 3000.0, 5000.0, 6500.0]
"""Up to near lift-off on both sides: with ring compliance preload and contact angle are
more correlated (-0.988 here); the loads near lift-off separate them enough that 20 Monte Carlo
samples agree with the linearised band (at -3000..7000 N the correlation was -0.997, the ratio 1.88)."""
TRUTH = {"preload.force_N": 2900.0, "nuts.test_nut.contact_angle_deg": 47.0}
ENV = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
MC_RTOL = 0.3
"""60 Monte Carlo samples: the sample standard deviation has a relative standard error of ~9 %;
0.3 is ~3.3 of those (and the linearisation error on top)."""


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", *map(str, args)], check=False,
                          capture_output=True, text=True, cwd=cwd, env=ENV, timeout=600)


def _scenario(tmp: Path, overlay: Path | None, name: str) -> Path:
    doc = yaml.safe_load((ROOT / "scenarios" / "quick.yaml").read_text())
    doc["name"] = name
    if overlay is not None:
        doc["rig_overlay"] = str(overlay)
    doc["outputs"]["plots"] = True
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def calibration(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("band")
    truth = dict(TRUTH, **{"nuts.counter_nut.contact_angle_deg": TRUTH["nuts.test_nut.contact_angle_deg"]})
    twin_load_test(tmp / "load.csv", default_rig_path(), truth, LOADS, noise_um=0.02, seed=3,
                   model_options={"load_steps": 2})
    doc = {"stage": "mechanical", "name": "mech2", "rig": str(default_rig_path()),
           "parameters": {"preload.force_N": {"lower": 1500.0, "upper": 4000.0},
                          "nuts.test_nut.contact_angle_deg": {"lower": 40.0, "upper": 50.0}},
           "load_test": {"data": "load.csv"}, "fit": {"starts": 2, "tolerance": 1e-8},
           "model_options": {"load_steps": 2}}
    (tmp / "mech.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    r = _cli("calibrate", tmp / "mech.yaml", "--out", tmp / "cal", cwd=tmp)
    assert r.returncode == 0, r.stderr
    return tmp


def test_quick_run_has_bands_matching_monte_carlo(calibration):
    tmp = calibration
    scenario = _scenario(tmp, tmp / "cal" / "rig_overlay.yaml", "quick_band")
    r = _cli("run", scenario, "--out", tmp / "run", "--backend", "inprocess", "--no-progress",
             "--calibration-result", tmp / "cal" / "result.json", cwd=tmp)
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp / "run" / "summary.json").read_text())
    u = s["uncertainty"]
    assert u["sigma"] == 2.0 and u["method"].startswith("linearised") and u["band_meaningful"]
    assert set(u["parameters"]) == set(TRUTH)
    assert u["warnings"] == [], u["warnings"]
    mc = u["monte_carlo_check"]
    assert mc["failed_samples"] == 0
    lin, mcs = np.array(mc["linearised_sigma"]), np.array(mc["monte_carlo_sigma"])
    assert np.all(lin > 0)
    # the calibration part of the band (2 sigma linearised) against 2 sigma of the Monte Carlo sample
    np.testing.assert_allclose(2 * mcs, 2 * lin, rtol=MC_RTOL)
    for lc in s["load_cases"]:
        for key in ("displacement_cold_um", "displacement_warm_um", "preload_cold_N", "preload_warm_N"):
            lo, hi = lc[f"{key}_band"]
            assert lo < lc[key] < hi, (key, lo, lc[key], hi)
            # centred on the run's own value (the in-process band model reproduces the run's solve)
            scale = 1e-4 if key.startswith("displacement") else 1e-2
            assert abs(0.5 * (lo + hi) - lc[key]) < scale, (key, 0.5 * (lo + hi), lc[key])
            assert 0.5 * (hi - lo) == pytest.approx(2 * lc[f"{key}_sigma"])
    assert (tmp / "run" / "plots" / "displacement_vs_load.png").stat().st_size > 0
    assert "warm displacement" in r.stdout


def test_rig_without_the_calibrated_values_exits_2_before_the_run(calibration):
    tmp = calibration
    scenario = _scenario(tmp, None, "quick_no_overlay")
    r = _cli("run", scenario, "--out", tmp / "run2", "--backend", "inprocess", "--no-progress",
             "--calibration-result", tmp / "cal" / "result.json", cwd=tmp)
    assert r.returncode == 2, r.stderr
    assert "rig_overlay" in r.stderr and "preload.force_N" in r.stderr
    assert not (tmp / "run2" / "timeseries.csv").exists()


def test_band_covers_the_true_warm_prediction(calibration):
    """The twin's point: run with the TRUE values (the ones the load test was made with) and the
    warm displacement and preload of every load case lie inside the calibrated run's 2 sigma band."""
    tmp = calibration
    truth = dict(TRUTH, **{"nuts.counter_nut.contact_angle_deg": TRUTH["nuts.test_nut.contact_angle_deg"]})
    overlay = {"overlay": {"rig": "wzl_test_rig", "data": "truth"},
               "values": {k: {"value": v, "source": "twin truth"} for k, v in truth.items()}}
    (tmp / "truth_overlay.yaml").write_text(yaml.safe_dump(overlay, sort_keys=False))
    banded = json.loads((tmp / "run" / "summary.json").read_text()) if (tmp / "run" / "summary.json").exists() \
        else None
    if banded is None:
        scenario = _scenario(tmp, tmp / "cal" / "rig_overlay.yaml", "quick_band3")
        r = _cli("run", scenario, "--out", tmp / "run3", "--backend", "inprocess", "--no-progress",
                 "--calibration-result", tmp / "cal" / "result.json", cwd=tmp)
        assert r.returncode == 0, r.stderr
        banded = json.loads((tmp / "run3" / "summary.json").read_text())
    r = _cli("run", _scenario(tmp, tmp / "truth_overlay.yaml", "quick_truth"), "--out", tmp / "truth",
             "--backend", "inprocess", "--no-progress", cwd=tmp)
    assert r.returncode == 0, r.stderr
    true = json.loads((tmp / "truth" / "summary.json").read_text())
    for lc, tc in zip(banded["load_cases"], true["load_cases"]):
        for key in ("displacement_warm_um", "preload_warm_N"):
            lo, hi = lc[f"{key}_band"]
            assert lo <= tc[key] <= hi, (lc["axial_load_N"], key, lo, tc[key], hi)
