"""A scenario with a rig overlay (e.g. the values a mechanical calibration wrote) runs with either
backend: in-process the rig is loaded with the overlay, the FMU backend builds FMUs that embed the
merged rig. Both give the same numbers, and the overlay's preload is the one the model uses."""
from __future__ import annotations

import pytest
from helpers import ROOT
from helpers.cache import private_cache

from ballscrew_cosim.coupling.sides import FMU, INPROCESS
from ballscrew_cosim.run import run_scenario
from ballscrew_cosim.scenario import load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

PRELOAD_N = 3100.0
"""The overlay of tests/reliability/test_sweep_reliability.py, byte for byte: the same merged rig,
so the same FMU build (its sources hash) and one compilation of its kernels for both tests."""


def _scenario(tmp_path):
    (tmp_path / "overlay.yaml").write_text(
        "overlay: {rig: wzl_test_rig, data: test}\n"
        f"values:\n  preload.force_N: {{value: {PRELOAD_N}, source: 'calibrated: test'}}\n", encoding="utf-8")
    text = (ROOT / "scenarios" / "quick.yaml").read_text(encoding="utf-8")
    text = text.replace("rig: wzl_test_rig", "rig: wzl_test_rig\nrig_overlay: overlay.yaml")
    text = text.replace("duration_s: 300", "duration_s: 60")
    (tmp_path / "overlay_quick.yaml").write_text(text, encoding="utf-8")
    return load_scenario(tmp_path / "overlay_quick.yaml")


def test_overlay_scenario_same_numbers_on_both_backends(tmp_path, monkeypatch):
    # its own cache, to see which FMUs the run builds there; the compiled kernels are the session's
    monkeypatch.setenv("BALLSCREW_CACHE_DIR", str(private_cache(tmp_path / "cache")))
    scenario = _scenario(tmp_path)
    assert scenario.rig_data.preload.force_N == PRELOAD_N
    assert scenario.rig_data.sources["preload.force_N"] == "calibrated: test"
    ours = run_scenario(scenario, tmp_path / INPROCESS, backend=INPROCESS, progress=False)
    fmu = run_scenario(scenario, tmp_path / FMU, backend=FMU, progress=False)
    built = list((tmp_path / "cache" / "fmus").glob("rig-*/BallScrewMechanical.fmu"))
    assert len(built) == 1  # FMUs for the merged rig, beside (not instead of) the shipped rig's
    for a, b in zip(ours["load_cases"], fmu["load_cases"]):
        for key in ("displacement_cold_um", "displacement_warm_um", "preload_cold_N", "preload_warm_N"):
            assert b[key] == pytest.approx(a[key], rel=1e-9, abs=1e-9)  # same code both ways (tests/fmu: 1e-9)
    # the overlay acts: the rig's own 2500 N preload gives another cold preload at 1000 N (2101 N,
    # tests/cosim/golden/quick_nuh.json); a stiffer preload leaves more after the same relief
    plain = load_scenario(ROOT / "scenarios" / "quick.yaml")
    base = run_scenario(plain, tmp_path / "plain", backend=INPROCESS, progress=False)
    assert ours["load_cases"][0]["preload_cold_N"] > base["load_cases"][0]["preload_cold_N"] + 300.0
    assert "overlay.yaml" in (tmp_path / FMU / "scenario.resolved.yaml").read_text()
