"""Tolerance rules: glob matching on the whole key or its last part, later rules win field by field."""
from __future__ import annotations

import pytest
from ballscrew_cosim.results.compare import compare_scalar
from ballscrew_cosim.results.tolerances import load_tolerances


def test_defaults_by_unit_suffix():
    tol = load_tolerances()
    # tolerances.yaml: "*_um" abs 0.01, "*_N" abs 0.5 rel 1e-4, "sensors_degC.*" abs 0.01
    assert tol.for_key("load_cases.1000N.displacement_warm_um").abs == 0.01
    n = tol.for_key("load_cases.1000N.preload_cold_N")
    assert (n.abs, n.rel, n.rule) == (0.5, 1.0e-4, "*_N")
    assert tol.for_key("sensors_degC.T3").abs == 0.01
    assert tol.ignored("wall_time_s") and tol.ignored("exchanges.iterations") and not tol.ignored("sensors_degC.T1")


def test_user_rules_override_only_the_fields_they_give():
    tol = load_tolerances(user_rules={"rules": {"displacement_*_um": {"abs": 0.02}, "sensors_degC.*": {"abs": 0.05}}})
    t = tol.for_key("load_cases.6000N.displacement_cold_um")
    assert (t.abs, t.rel, t.time_s, t.rule) == (0.02, 0.0, 2.0, "displacement_*_um")
    assert tol.for_key("load_cases.6000N.sensor_displacement_cold_um").abs == 0.01   # the glob does not match it
    assert tol.for_key("sensors_degC.T1").abs == 0.05


@pytest.mark.parametrize("ref, cand, ok", [(100.0, 100.5, True), (100.0, 100.51, False), (1e4, 1e4 + 1.0, True),
                                           (1e4, 1e4 + 1.01, False), (float("nan"), float("nan"), True),
                                           (1.0, float("nan"), False)])
def test_number_within_max_of_abs_and_rel(ref, cand, ok):
    tol = load_tolerances().for_key("x_N")   # abs 0.5, rel 1e-4: allowed max(0.5, 1e-4 |ref|)
    assert compare_scalar("x_N", ref, cand, tol).passed is ok


def test_a_bad_tolerance_file_names_the_key(tmp_path):
    from ballscrew_rig import UserInputError

    bad = tmp_path / "t.yaml"
    bad.write_text("rules:\n  '*_um': {abs: -1}\n")
    with pytest.raises(UserInputError, match=r"abs"):
        load_tolerances([bad])
