"""The fidelity keys of the scenario (``friction.scaling``, ``load_cases.nut_position_m``,
``mechanics.radial_thermal_expansion``, ``mechanics.ring_compliance``): defaults, what they pass to
both backends, and the user mistakes (exit code 2, one message naming key, value and what is allowed).
"""
from __future__ import annotations

from pathlib import Path

import pytest

from ballscrew_cosim.cli import main
from helpers.scenarios import MINIMAL_SCENARIO_YAML
from ballscrew_cosim.coupling.fmu_parameters import mechanical_parameters_fmi, thermal_parameters_fmi
from ballscrew_cosim.coupling.scenario_inputs import mechanical_options
from ballscrew_cosim.scenario import load_scenario

GOOD = MINIMAL_SCENARIO_YAML


def _scenario(tmp_path: Path, rig_path: Path, extra: str = "") -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(GOOD.format(rig=rig_path) + extra, encoding="utf-8")
    return path


def _validate(path: Path, capsys) -> tuple[int, str]:
    code = main(["validate", str(path)])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def test_defaults(tmp_path, rig_path):
    """Defaults: the measured curve unscaled, radial expansion and ring compliance on, the cold load
    test where the cycle starts (the start of the travel region) and the warm one where it ends;
    the resolved file keeps the rule (no single position)."""
    sc = load_scenario(_scenario(tmp_path, rig_path))
    lo, _ = sc.rig_data.nut_center_range_m()
    assert sc.friction.scaling == "none"
    assert sc.mechanics.radial_thermal_expansion is True and sc.mechanics.ring_compliance is True
    assert sc.load_case_nut_positions_m == (pytest.approx(lo, abs=1e-12), sc.cycle().nut_position(sc.duration_s))
    assert sc.resolved_dict()["load_cases"]["nut_position_m"] is None


def test_keys_reach_both_backends(tmp_path, rig_path):
    """MechanicalOptions fields and the mechanical FMU's parameters of the same names; the FMU has no
    ambient_temperature any more, only the initial temperature; the thermal FMU runs its internal cycle."""
    extra = ("friction:\n  scaling: olaru\nmechanics:\n  radial_thermal_expansion: false\n  ring_compliance: false\n"
             "initial_temperature_degC: 25\n")
    sc = load_scenario(_scenario(tmp_path, rig_path, extra))
    opts = mechanical_options(sc)
    assert (opts["friction_scaling"], opts["radial_thermal_expansion"], opts["ring_compliance"]) == ("olaru", False, False)
    fmi = mechanical_parameters_fmi(sc)
    assert (fmi["friction_scaling"], fmi["radial_thermal_expansion"], fmi["ring_compliance"]) == ("olaru", False, False)
    assert "ambient_temperature" not in fmi and fmi["initial_temperature"] == pytest.approx(298.15)
    thermal = thermal_parameters_fmi(sc)
    assert thermal["internal_cycle"] is True and thermal["cycle_max_speed"] == pytest.approx(500 * 3.141592653589793 / 30)
    assert "internal_stribeck_friction" not in thermal


def test_load_case_position_outside_travel(tmp_path, rig_path, capsys):
    code, err = _validate(_scenario(tmp_path, rig_path, "load_cases:\n  nut_position_m: 3.0\n"), capsys)
    assert code == 2 and "load_cases.nut_position_m" in err and "3.0" in err and "allowed" in err


def test_unknown_scaling_lists_allowed(tmp_path, rig_path, capsys):
    code, err = _validate(_scenario(tmp_path, rig_path, "friction:\n  scaling: coulomb\n"), capsys)
    assert code == 2 and "friction.scaling" in err and "'coulomb'" in err and "steinert" in err and "olaru" in err
