"""A mechanical calibration and its rig as a careless user meets them, through the CLI: an
undetermined parameter gets no standard error (valid JSON, refused by a run's band), absurd load
test values and a rig that `validate` refuses are refused by `calibrate` too (exit 2, one message
naming the key)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from ballscrew_rig import default_rig_path

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

ROOT = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")


def _cli(*args, cwd, timeout=300):
    return subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", *map(str, args)], check=False,
                          capture_output=True, text=True, cwd=cwd, env=ENV, timeout=timeout)


def _strict_json(text: str):
    """json.loads that refuses NaN and Infinity (Python's default reads them; JSON has neither)."""
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def _calibration(tmp: Path, csv: str, rig: Path | None = None) -> Path:
    (tmp / "load.csv").write_text(csv)
    doc = {"stage": "mechanical", "name": "m", "rig": str(rig or default_rig_path()),
           "parameters": {"preload.force_N": {"lower": 1500.0, "upper": 4000.0},
                          "load_test.force_offset_N": {"lower": -500.0, "upper": 500.0}},
           "load_test": {"data": "load.csv"}, "fit": {"starts": 1, "max_evaluations": 20},
           "model_options": {"load_steps": 1}}
    path = tmp / "m.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_a_test_at_0_N_only_determines_nothing_and_says_so(tmp_path):
    """At 0 N the sensor reads 0 whatever the preload: the preload is undetermined, its standard
    error is null (not 0.0, not Infinity), the file is valid JSON, and a run refuses it for a band."""
    cal = _calibration(tmp_path, "axial_load_N,displacement_um\n0,0.0\n0,0.01\n0,-0.01\n0,0.0\n")
    r = _cli("calibrate", cal, "--out", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    result = _strict_json((tmp_path / "out" / "result.json").read_text())
    assert result["standard_errors"]["preload.force_N"] is None
    assert "not determined" in result["identifiability"]
    scenario = yaml.safe_load((ROOT / "scenarios" / "quick.yaml").read_text())
    scenario.update(rig_overlay=str(tmp_path / "out" / "rig_overlay.yaml"), duration_s=30.0)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(scenario))
    r = _cli("run", tmp_path / "s.yaml", "--backend", "inprocess", "--no-progress", "--out", tmp_path / "run",
             "--calibration-result", tmp_path / "out" / "result.json", cwd=tmp_path)
    assert r.returncode == 2 and "standard_errors.preload.force_N" in r.stderr, r.stderr


def test_an_absurd_displacement_is_refused(tmp_path):
    cal = _calibration(tmp_path, "axial_load_N,displacement_um\n1000,0.5\n2000,1e300\n3000,1.8\n4000,2.5\n")
    r = _cli("calibrate", cal, "--out", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 2 and "displacement_um" in r.stderr and "line(s) 3" in r.stderr, r.stderr
    assert not (tmp_path / "out" / "result.json").exists()


@pytest.mark.parametrize("key, value", [("touch_point_z_m", 5.0), ("holder_length_m", 1.0e6)])
def test_a_displacement_sensor_off_the_rig_is_refused_by_validate_and_calibrate(tmp_path, key, value):
    rig = yaml.safe_load(default_rig_path().read_text())
    rig["displacement_sensor"][key]["value"] = value
    rig_path = tmp_path / "rig.yaml"
    rig_path.write_text(yaml.safe_dump(rig, sort_keys=False))
    scenario = yaml.safe_load((ROOT / "scenarios" / "quick.yaml").read_text())
    scenario["rig"] = str(rig_path)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(scenario))
    r = _cli("validate", tmp_path / "s.yaml", cwd=tmp_path)
    assert r.returncode == 2 and f"displacement_sensor.{key}" in r.stderr, r.stderr
    cal = _calibration(tmp_path, "axial_load_N,displacement_um\n1000,0.5\n2000,1.2\n3000,1.8\n4000,2.5\n", rig_path)
    r = _cli("calibrate", cal, "--out", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 2 and f"displacement_sensor.{key}" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_an_overlay_value_the_rig_checks_refuse_names_the_overlay(tmp_path):
    """A value that only the overlay brings in is named with the overlay file, not only the shipped
    rig (the user has to change the overlay)."""
    overlay = tmp_path / "ov.yaml"
    overlay.write_text("values:\n  displacement_sensor.touch_point_z_m: {value: 5.0, source: 'assumed: test'}\n")
    scenario = yaml.safe_load((ROOT / "scenarios" / "quick.yaml").read_text())
    scenario["rig_overlay"] = str(overlay)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(scenario))
    r = _cli("validate", tmp_path / "s.yaml", cwd=tmp_path)
    assert r.returncode == 2 and str(overlay) in r.stderr and "touch_point_z_m" in r.stderr, r.stderr
