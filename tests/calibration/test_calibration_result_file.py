"""``ballscrew run --calibration-result FILE``: a result.json that cannot give a band is refused
before the run with one message naming the key, the value and what is allowed (exit 2), through
the CLI as a user meets it; and the shipped one gives a band with its thermal and position parts."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "scenarios" / "calibrated" / "wzl_cold"
ENV = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")


def _cli(*args, cwd, timeout=120):
    return subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", *map(str, args)], check=False,
                          capture_output=True, text=True, cwd=cwd, env=ENV, timeout=timeout)


@pytest.fixture(scope="module")
def scenario(tmp_path_factory) -> Path:
    """quick.yaml on the calibrated WZL rig (the shipped overlay), 60 s, no plots."""
    tmp = tmp_path_factory.mktemp("calres")
    doc = yaml.safe_load((ROOT / "scenarios" / "quick.yaml").read_text())
    doc.update(name="calres", duration_s=60.0, rig_overlay=str(SHIPPED / "rig_overlay.yaml"))
    doc["outputs"].update(plots=False, record_every_s=10.0)
    doc["load_cases"] = {"axial_loads_N": [1000.0, 4000.0]}
    path = tmp / "calres.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _result(**changes) -> dict:
    data = json.loads((SHIPPED / "result.json").read_text())
    for key, value in changes.items():
        node = data
        *path, leaf = key.split("/")
        for part in path:
            node = node[part]
        node[leaf] = value
    return data


CASES = {
    "zero standard error": ({"standard_errors/preload.force_N": 0.0}, "standard_errors.preload.force_N"),
    "negative standard error": ({"standard_errors/preload.force_N": -5.0}, "standard_errors.preload.force_N"),
    "huge standard error": ({"standard_errors/preload.force_N": 1e300}, "standard_errors.preload.force_N"),
    "correlation diagonal 0": ({"correlation": [[0.0, 0.1], [0.1, 1.0]]}, "correlation"),
    "correlation diagonal -1": ({"correlation": [[-1.0, 0.1], [0.1, 1.0]]}, "correlation"),
    "correlation not a correlation": ({"correlation": [[1.0, 0.9], [-0.9, 1.0]]}, "correlation"),
    "parameters a number": ({"parameters": 5}, "parameters"),
    "parameters null": ({"parameters": None}, "parameters"),
    "targets a number": ({"targets": 5}, "targets"),
    "another rig": ({"rig_sha256": "0" * 64}, "another rig file"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_result_is_refused_before_the_run(scenario, tmp_path, case):
    changes, named = CASES[case]
    bad = tmp_path / "result.json"
    bad.write_text(json.dumps(_result(**changes)))
    r = _cli("run", scenario, "--backend", "inprocess", "--no-progress", "--out", tmp_path / "out",
             "--calibration-result", bad, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert named in r.stderr and "allowed" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("special", ["/dev/zero", "fifo"])
def test_a_device_or_fifo_is_refused_at_once(scenario, tmp_path, special):
    path = Path(special)
    if special == "fifo":
        path = tmp_path / "result.fifo"
        os.mkfifo(path)
    r = _cli("run", scenario, "--backend", "inprocess", "--no-progress", "--out", tmp_path / "out",
             "--calibration-result", path, cwd=tmp_path, timeout=60)
    assert r.returncode == 2 and "not a regular file" in r.stderr, r.stderr


def test_the_shipped_result_gives_a_band_with_every_source(scenario, tmp_path):
    """The band holds the calibration's covariance and the thermal and position parts; each part is
    the sensitivity times the stated sigma (the summary's own sensitivities, exact), and the warm
    displacement's sensitivity to the nut temperature is the +/- 0.3 um/K the thesis' mechanism
    gives (§6.5: the nut longer than the spindle under it; 0.2-0.4 accepted)."""
    r = _cli("run", scenario, "--backend", "inprocess", "--no-progress", "--out", tmp_path / "out",
             "--calibration-result", SHIPPED / "result.json", cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "width" in r.stdout
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    u = summary["uncertainty"]
    assert u["band_meaningful"] is True
    for i, case in enumerate(summary["load_cases"]):
        parts = case["displacement_warm_um_sigma_parts"]
        assert parts["nut_temperature"] == pytest.approx(
            abs(u["sensitivities"]["displacement_warm_um_per_K_nut"][i]) * u["temperature_sigma_K"]["nut"], rel=1e-12)
        assert 0.2 < u["sensitivities"]["displacement_warm_um_per_K_nut"][i] < 0.4
        assert case["displacement_warm_um_sigma"] == pytest.approx(
            sum(v ** 2 for v in parts.values()) ** 0.5, rel=1e-12)
        lo, hi = case["displacement_warm_um_band"]
        assert hi - lo == pytest.approx(2 * u["sigma"] * case["displacement_warm_um_sigma"], rel=1e-9)
        assert case["displacement_cold_um_sigma_parts"]["nut_temperature"] == 0.0
