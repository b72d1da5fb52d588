"""Every user mistake in a scenario file: exit code 2 and one message naming key, value, allowed.

Reference: issue 2 item 6 and DESIGN.md "Scenario YAML". Each test runs ``ballscrew validate``
through :func:`ballscrew_cosim.cli.main` and asserts the exit code and the words of the message.
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from ballscrew_cosim.cli import main

GOOD = """\
name: t
rig: {rig}
duration_s: 600
operating_cycle:
  travel_length_mm: 300
  max_speed_rpm: 500
"""


def _write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _good(rig_path: Path, extra: str = "") -> str:
    return GOOD.format(rig=rig_path) + extra


def _validate(path: Path, capsys) -> tuple[int, str]:
    code = main(["validate", str(path)])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def test_good_scenario_passes(tmp_path, rig_path, capsys):
    code = main(["validate", str(_write(tmp_path, _good(rig_path)))])
    assert code == 0  # the baseline every bad case below differs from in one key


def test_empty_file(tmp_path, capsys):
    code, err = _validate(_write(tmp_path, "\n  \n"), capsys)
    assert code == 2 and "is empty" in err and "mapping" in err


def test_not_yaml(tmp_path, capsys):
    code, err = _validate(_write(tmp_path, "name: [unclosed\nrig: x\n"), capsys)
    assert code == 2 and "not valid YAML" in err and "line" in err


def test_top_level_not_mapping(tmp_path, capsys):
    code, err = _validate(_write(tmp_path, "- a\n- b\n"), capsys)
    assert code == 2 and "top level is a list" in err and "allowed: a mapping" in err


def test_unknown_key_suggests_close_match(tmp_path, rig_path, capsys):
    text = _good(rig_path).replace("duration_s", "duraton_s")
    code, err = _validate(_write(tmp_path, text), capsys)
    assert code == 2 and "unknown key 'duraton_s'" in err and "Did you mean 'duration_s'?" in err


def test_unknown_nested_key_suggests_close_match(tmp_path, rig_path, capsys):
    code, err = _validate(_write(tmp_path, _good(rig_path, "coupling:\n  methd: nuh\n")), capsys)
    assert code == 2 and "coupling.methd" in err and "Did you mean 'method'?" in err


def test_wrong_type(tmp_path, rig_path, capsys):
    text = _good(rig_path).replace("duration_s: 600", "duration_s: long")
    code, err = _validate(_write(tmp_path, text), capsys)
    assert code == 2 and "'duration_s'" in err and "'long'" in err and "number" in err


def test_out_of_range_number(tmp_path, rig_path, capsys):
    code, err = _validate(_write(tmp_path, _good(rig_path, "ambient_degC: 500\n")), capsys)
    assert code == 2 and "'ambient_degC'" in err and "500" in err and "at most 100" in err


def test_non_finite_number(tmp_path, rig_path, capsys):
    code, err = _validate(_write(tmp_path, _good(rig_path, "ambient_degC: .nan\n")), capsys)
    assert code == 2 and "'ambient_degC'" in err and "nan" in err and "finite" in err


def test_zero_duration(tmp_path, rig_path, capsys):
    text = _good(rig_path).replace("duration_s: 600", "duration_s: 0")
    code, err = _validate(_write(tmp_path, text), capsys)
    assert code == 2 and "'duration_s'" in err and "value 0" in err and "greater than 0" in err


def test_negative_increment(tmp_path, rig_path, capsys):
    code, err = _validate(_write(tmp_path, _good(rig_path, "thermal:\n  time_increment_s: -1\n")), capsys)
    # the thermal model's own lower bound (ballscrew_thermal.inputs.check_settings: 1e-6 s)
    assert code == 2 and "thermal.time_increment_s" in err and "-1" in err and "at least 1e-06" in err


def test_uh_without_exchange_steps(tmp_path, rig_path, capsys):
    code, err = _validate(_write(tmp_path, _good(rig_path, "coupling:\n  method: uh\n")), capsys)
    assert code == 2 and "'coupling'" in err and "needs exchange_steps" in err


def test_unknown_choice_lists_allowed(tmp_path, rig_path, capsys):
    code, err = _validate(_write(tmp_path, _good(rig_path, "mapping:\n  method: nearest\n")), capsys)
    assert code == 2 and "mapping.method" in err and "'nearest'" in err and "weighted_mean_v2" in err


def test_missing_rig_file(tmp_path, rig_path, capsys):
    text = _good(rig_path).replace(str(rig_path), "rigs/nowhere.yaml")
    code, err = _validate(_write(tmp_path, text), capsys)
    assert code == 2 and "'rig'" in err and "rigs/nowhere.yaml" in err and "does not exist" in err


def test_duplicate_keys(tmp_path, rig_path, capsys):
    code, err = _validate(_write(tmp_path, _good(rig_path, "duration_s: 700\n")), capsys)
    assert code == 2 and "duplicate key 'duration_s'" in err and "line" in err


def test_yaml_tag_constructing_objects_is_refused(tmp_path, rig_path, capsys):
    marker = tmp_path / "pwned"
    text = _good(rig_path, f"description: !!python/object/apply:os.system ['touch {marker}']\n")
    code, err = _validate(_write(tmp_path, text), capsys)
    assert code == 2 and "tag" in err and "not allowed" in err
    assert not marker.exists()  # nothing was executed


def test_custom_tag_is_refused(tmp_path, rig_path, capsys):
    code, err = _validate(_write(tmp_path, _good(rig_path, "description: !include other.yaml\n")), capsys)
    assert code == 2 and "tag '!include'" in err


def test_absurdly_deep_nesting(tmp_path, capsys):
    text = "a: " + "[" * 5000 + "]" * 5000 + "\n"
    start = time.perf_counter()
    code, err = _validate(_write(tmp_path, text), capsys)
    assert code == 2 and ("nesting" in err or "not valid YAML" in err)
    assert time.perf_counter() - start < 30  # bounded: a generous guard against a hang, not a benchmark


def test_huge_file(tmp_path, capsys):
    path = tmp_path / "huge.yaml"
    with path.open("w") as fh:
        fh.write("name: x\ndescription: '" + "x" * 3_000_000 + "'\n")
    code, err = _validate(path, capsys)
    assert code == 2 and "bytes" in err and "at most 2000000" in err


def test_alias_bomb_is_bounded(tmp_path, capsys):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    code, err = _validate(_write(tmp_path, "\n".join(lines) + "\n"), capsys)
    assert code == 2 and "YAML nodes" in err


def test_travel_outside_region(tmp_path, rig_path, capsys):
    text = _good(rig_path).replace("travel_length_mm: 300", "travel_length_mm: 900")
    code, err = _validate(_write(tmp_path, text), capsys)
    assert code == 2 and "'operating_cycle'" in err and "allowed: within" in err


def test_relative_rig_path_resolves_against_scenario_file(tmp_path, rig_path, capsys):
    (tmp_path / "rigs").mkdir()
    (tmp_path / "rigs" / "r.yaml").write_text(rig_path.read_text())
    sub = tmp_path / "elsewhere"
    sub.mkdir()
    path = _write(tmp_path, _good(rig_path).replace(str(rig_path), "rigs/r.yaml"))
    import os
    cwd = os.getcwd()
    os.chdir(sub)
    try:
        assert main(["validate", str(path)]) == 0  # resolved next to the scenario, not the cwd
    finally:
        os.chdir(cwd)


def test_console_script_exit_code_and_no_traceback(tmp_path):
    path = _write(tmp_path, "- not a mapping\n")
    proc = subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", "validate", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "top level" in proc.stderr
