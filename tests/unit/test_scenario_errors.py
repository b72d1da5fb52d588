"""Every user mistake in a scenario file: exit code 2 and one message naming key, value, allowed.

Reference: the scenario contract (README, docs/interfaces.md). Each test runs ``ballscrew validate``
through :func:`ballscrew_cosim.cli.main` and asserts the exit code and the words of the message.
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from ballscrew_cosim.cli import main
from helpers.scenarios import MINIMAL_SCENARIO_YAML

GOOD = MINIMAL_SCENARIO_YAML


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


@pytest.mark.slow
@pytest.mark.subprocess
def test_console_script_exit_code_and_no_traceback(tmp_path):
    path = _write(tmp_path, "- not a mapping\n")
    proc = subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", "validate", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "top level" in proc.stderr


# -- what a user sees, through the console script in a subprocess ------------------------
def _cli(*args: str) -> tuple[int, str]:
    """``ballscrew <args>`` in a subprocess: exit code and stderr (never a traceback, one line)."""
    proc = subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", *args], capture_output=True, text=True,
                          timeout=300)
    assert "Traceback" not in proc.stderr
    return proc.returncode, proc.stderr


def _one_line_error(code: int, err: str, *words: str) -> None:
    """Exit 2, exactly one line on stderr, naming every one of ``words`` and what is allowed."""
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert "allowed" in err, err
    for word in words:
        assert word in err, (word, err)


CO_SIMULATION_MODULES = ("ballscrew_cosim.run", "ballscrew_cosim.coupling.master", "ballscrew_cosim.fmi.build",
                         "ballscrew_thermal", "numba", "pandas")


@pytest.mark.slow
@pytest.mark.subprocess
def test_validate_and_a_refused_run_load_no_co_simulation(tmp_path, rig_path):
    """``ballscrew validate`` and a ``ballscrew run`` whose scenario is refused need the scenario
    schema only: the co-simulation and the models (:data:`CO_SIMULATION_MODULES`: the FMI layer, the
    thermal model with numba, pandas) are not imported for them (1.9 -> 0.6 s a call), and they say
    what they said before (exit 0 / 2)."""
    bad = _write(tmp_path, _good(rig_path).replace("duration_s: 600", "duration_s: -1"), "bad.yaml")
    good = _write(tmp_path, _good(rig_path), "good.yaml")
    probe = ("import sys; from ballscrew_cosim.cli import main; code = main(sys.argv[1:]); "
             f"print(code, [m for m in {CO_SIMULATION_MODULES!r} if m in sys.modules])")
    for args, code, stream in ((["validate", str(good)], 0, "stdout"),
                               (["run", str(bad), "--out", str(tmp_path / "o")], 2, "stderr")):
        proc = subprocess.run([sys.executable, "-c", probe, *args], capture_output=True, text=True, timeout=120)
        assert proc.stdout.splitlines()[-1] == f"{code} []", (args, proc.stdout, proc.stderr)
        if stream == "stdout":
            assert proc.stdout.startswith(f"{good}: OK  scenario 't', 600 s"), proc.stdout
        else:
            _one_line_error(2, proc.stderr, "'duration_s'", "-1")
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
@pytest.mark.subprocess
@pytest.mark.parametrize("extra, words", [
    # the air property table starts at 230 K (ballscrew_thermal.air.TABLE_T_MIN_K); run crashed with
    # "film temperature outside the air table" before the fix
    ("ambient_degC: -45\n", ["'ambient_degC'", "-45", "at least -43", "230 K"]),
    ("ambient_degC: -50\n", ["'ambient_degC'", "-50", "at least -43"]),
    # the thermal model accepts initial temperatures up to 400 K = 126.85 degC (inputs.check_settings)
    ("initial_temperature_degC: 200\n", ["'initial_temperature_degC'", "200", "at most 126.85", "400 K"]),
    # thermal model: time_increment_s >= 1e-6 (inputs.check_settings); run named 'thermal model ...' before
    ("thermal:\n  time_increment_s: 1e-300\n", ["'thermal.time_increment_s'", "1e-300", "at least 1e-06"]),
    ("friction:\n  load_case: .nan\n", ["'friction.load_case'", "nan", "finite axial load"]),
    # record_every_s 1e-9 hung the recorder: rows are taken at the ends of increments (1 s here)
    ("outputs:\n  record_every_s: 1e-9\n", ["'outputs.record_every_s'", "1e-09", "at least thermal.time_increment_s = 1 s"]),
    ("outputs:\n  gif:\n    enabled: true\n    frame_interval_s: 1e-6\n",
     ["'outputs.gif.frame_interval_s'", "1e-06", "at most 1000 frames"]),
    # 600 s / 0.3 s = 2000 frames > 1000
    ("thermal:\n  time_increment_s: 0.3\noutputs:\n  record_every_s: 1\n  gif:\n    enabled: true\n    frame_interval_s: 0.3\n",
     ["'outputs.gif.frame_interval_s'", "0.3", "at least duration_s / 1000 = 0.6 s"]),
    ("outputs:\n  gif:\n    enabled: true\n    temperature_range_degC: [30, 20]\n",
     ["'outputs.gif.temperature_range_degC'", "[30.0, 20.0]", "low < high"]),
    ("load_cases:\n  axial_loads_N: [" + ", ".join(["1000"] * 100000) + "]\n",
     ["'load_cases.axial_loads_N'", "100000 loads", "1 to 1000 axial loads"]),
    ("load_cases:\n  axial_loads_N: [1000, '2000']\n", ["'load_cases.axial_loads_N[1]'", "'2000'", "a number, not text"]),
    # run: 'solver failure: ... residual nan' after numpy overflow warnings (found probing extreme valid values)
    ("mechanics:\n  preload_N: 1e300\n", ["'mechanics.preload_N'", "1e+300", "at most 1000000"]),
])
def test_validate_refuses_what_run_refused_or_hung_on(tmp_path, rig_path, extra, words):
    _one_line_error(*_cli("validate", str(_write(tmp_path, _good(rig_path, extra)))), *words)


@pytest.mark.slow
@pytest.mark.subprocess
@pytest.mark.parametrize("old, new, words", [
    ("duration_s: 600", "duration_s: true", ["'duration_s'", "True", "not true/false"]),     # ran 1 s before
    ("duration_s: 600", 'duration_s: "3_0_0"', ["'duration_s'", "'3_0_0'", "not text"]),   # ran 300 s before
    ("duration_s: 600", "duration_s: 3_0_0", ["'duration_s'", "'3_0_0'", "not text"]),     # YAML 1.1 int 300
    ("duration_s: 600", "duration_s: 0x258", ["'duration_s'", "'0x258'", "not text"]),     # YAML 1.1 hex 600
    ("name: t", "name: '..'", ["'name'", "'..'", "'.' and '..' would write into another folder"]),
    ("name: t", "name: '.'", ["'name'", "'.'", "starting with a letter"]),
    ("name: t", "name: .hidden", ["'name'", "'.hidden'", "starting with a letter"]),
    # several keys: the message names the key, not the whole file as the value of <top level>
    ("duration_s: 600", "duration_s: 60\nthermal:\n  time_increment_s: 100", ["'thermal.time_increment_s'", "100",
                                                                            "at most duration_s = 60"]),
])
def test_strict_types_names_and_cross_key_messages(tmp_path, rig_path, old, new, words):
    code, err = _cli("validate", str(_write(tmp_path, _good(rig_path).replace(old, new))))
    _one_line_error(code, err, *words)
    assert "<top level>" not in err and "{'name'" not in err


def test_yaml_12_numbers_are_numbers(tmp_path, rig_path):
    """YAML 1.2: 2e1 is the number 20 (PyYAML's YAML 1.1 reads it as text), 010 is ten (1.1: octal 8)."""
    from ballscrew_cosim.scenario import load_scenario

    s = load_scenario(_write(tmp_path, _good(rig_path, "ambient_degC: 2e1\nmapping:\n  minimum_nodes: 010\n")))
    assert s.ambient_degC == 20.0 and s.mapping.minimum_nodes == 10


@pytest.mark.slow
@pytest.mark.subprocess
@pytest.mark.parametrize("junk, words", [("\x00", ["U+0000", "line 1"]), ("\x07", ["U+0007"]), ("\x1b", ["U+001B"])])
def test_control_character_in_scenario(tmp_path, rig_path, junk, words):
    path = tmp_path / "s.yaml"
    path.write_text(_good(rig_path).replace("name: t", f"name: t{junk}"), encoding="utf-8")
    _one_line_error(*_cli("validate", str(path)), "control character", *words)


@pytest.mark.slow
@pytest.mark.subprocess
def test_escaped_control_character_in_scenario(tmp_path, rig_path):
    """'\\0' as a YAML escape is a NUL inside the value (the rig path then crashed with 'embedded null byte')."""
    text = _good(rig_path).replace(f"rig: {rig_path}", 'rig: "a\\0b.yaml"')
    _one_line_error(*_cli("validate", str(_write(tmp_path, text))), "U+0000", "line 2")


@pytest.mark.slow
@pytest.mark.subprocess
def test_control_character_in_rig(tmp_path, rig_path):
    rig = tmp_path / "rig.yaml"
    rig.write_text(rig_path.read_text().replace("name: WZL", "name: W\x07ZL", 1), encoding="utf-8")
    _one_line_error(*_cli("validate", str(_write(tmp_path, _good(rig)))), "rig file", "U+0007")


@pytest.mark.slow
@pytest.mark.subprocess
def test_rig_symlink_loop(tmp_path, rig_path):
    (tmp_path / "a.yaml").symlink_to(tmp_path / "b.yaml")
    (tmp_path / "b.yaml").symlink_to(tmp_path / "a.yaml")
    text = _good(rig_path).replace(str(rig_path), "a.yaml")
    _one_line_error(*_cli("validate", str(_write(tmp_path, text))), "'rig'", "a.yaml", "symlink loop")
    _one_line_error(*_cli("rig-info", str(tmp_path / "a.yaml")), "a.yaml", "symlink loop")


@pytest.mark.slow
@pytest.mark.subprocess
def test_directory_as_rig_or_scenario(tmp_path, rig_path):
    (tmp_path / "rigdir.yaml").mkdir()
    text = _good(rig_path).replace(str(rig_path), "rigdir.yaml")
    _one_line_error(*_cli("validate", str(_write(tmp_path, text))), "'rig'", "is a directory")
    _one_line_error(*_cli("validate", str(tmp_path)), "is a directory")
    _one_line_error(*_cli("rig-info", str(tmp_path / "rigdir.yaml")), "is a directory")


def test_unreadable_rig(tmp_path, rig_path, capsys, monkeypatch):
    """Permission denied (simulated: the tests may run as root, who reads every file)."""
    import ballscrew_rig.safe_yaml as safe_yaml

    rig = tmp_path / "rig.yaml"
    rig.write_text(rig_path.read_text())
    path = _write(tmp_path, _good(rig))
    monkeypatch.setattr(safe_yaml.os, "access", lambda p, mode: Path(p) != rig)
    code, err = _validate(path, capsys)
    assert code == 2 and "cannot be read (permission denied)" in err and str(rig) in err
    monkeypatch.undo()

    real_open = Path.open

    def failing_open(self, *args, **kwargs):  # readable by its mode bits, failing when read (e.g. NFS, EIO)
        if self == rig:
            raise PermissionError(13, "Permission denied")
        return real_open(self, *args, **kwargs)

    monkeypatch.setattr(Path, "open", failing_open)
    code, err = _validate(path, capsys)
    assert code == 2 and "cannot be read (Permission denied)" in err


def test_numpy_numbers_in_messages_are_plain(capsys):
    """A value computed with NumPy (a sweep, a calibration) reads 144.0 in a message, not np.float64(144.0)."""
    import numpy as np

    from ballscrew_cosim.scenario import OperatingCycle
    from ballscrew_rig import UserInputError
    from ballscrew_rig.validation import validate_or_raise

    with pytest.raises(UserInputError) as info:
        validate_or_raise(OperatingCycle, {"travel_length_mm": np.float64(-144.0), "max_speed_rpm": 500}, "sweep")
    assert "value -144.0;" in str(info.value) and "np." not in str(info.value)


def test_scenario_bounds_are_the_thermal_models():
    """The bounds validate applies are those the thermal model checks at run time (independent
    reference: ballscrew_thermal.inputs.check_settings and the air table of the convection)."""
    import numpy as np

    from ballscrew_cosim import scenario as sc
    from ballscrew_rig import UserInputError
    from ballscrew_rig.units import KELVIN_OFFSET_K
    from ballscrew_thermal.air import TABLE_T_MAX_K, TABLE_T_MIN_K, air_property_rows
    from ballscrew_thermal.convection import film_air
    from ballscrew_thermal.inputs import check_settings

    check_settings(sc.MIN_TIME_INCREMENT_S, sc.MAX_INITIAL_TEMPERATURE_DEGC + KELVIN_OFFSET_K, 1.0, 4)
    with pytest.raises(UserInputError, match="time_increment_s"):
        check_settings(sc.MIN_TIME_INCREMENT_S * 0.99, 293.15, 1.0, 4)
    with pytest.raises(UserInputError, match="initial_temperature_K"):
        check_settings(1.0, sc.MAX_INITIAL_TEMPERATURE_DEGC + KELVIN_OFFSET_K + 1e-9, 1.0, 4)
    from ballscrew_cosim.scenario.limits import AIR_TABLE_MAX_K, AIR_TABLE_MIN_K

    assert (AIR_TABLE_MIN_K, AIR_TABLE_MAX_K) == (TABLE_T_MIN_K, TABLE_T_MAX_K)   # written twice, held equal
    lowest_K = sc.MIN_TEMPERATURE_DEGC + KELVIN_OFFSET_K
    assert TABLE_T_MIN_K <= lowest_K <= TABLE_T_MIN_K + 1.0  # the table's start, rounded up to whole degC
    film_air(lowest_K, air_property_rows(), np.zeros(4))  # air and bodies at the lowest: inside the table
    assert sc.MAX_INITIAL_TEMPERATURE_DEGC + KELVIN_OFFSET_K <= TABLE_T_MAX_K   # the highest: inside it too


@pytest.mark.slow
@pytest.mark.subprocess
def test_run_at_the_temperature_bounds_is_finite(tmp_path, rig_path):
    """A short run at the lowest ambient and the highest initial temperature validate allows: exit 0
    and finite numbers (before the fix -45 degC crashed; the bounds are now exactly what runs)."""
    import json
    import math

    from ballscrew_cosim.scenario import MAX_INITIAL_TEMPERATURE_DEGC, MIN_TEMPERATURE_DEGC

    text = _good(rig_path).replace("duration_s: 600", "duration_s: 10") + (
        f"ambient_degC: {MIN_TEMPERATURE_DEGC}\ninitial_temperature_degC: {MAX_INITIAL_TEMPERATURE_DEGC}\n"
        "load_cases:\n  axial_loads_N: [1000]\noutputs:\n  plots: false\n  record_every_s: 5\n")
    code, err = _cli("run", str(_write(tmp_path, text)), "--backend", "inprocess", "--no-progress",
                     "--out", str(tmp_path / "out"))
    assert code == 0, err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert all(math.isfinite(v) for v in summary["sensors_degC"].values())
    # the bodies cool from 126.85 degC towards -43 degC air; the friction heat of 10 s adds < 1 K (nut:
    # about 0.5 N m x 52 rad/s = 26 W into about 1 kg x 470 J/(kg K): 0.55 K), so every sensor lies between
    # the air and the initial temperature + 1 K
    assert all(MIN_TEMPERATURE_DEGC <= v <= MAX_INITIAL_TEMPERATURE_DEGC + 1.0 for v in summary["sensors_degC"].values())


@pytest.mark.slow
@pytest.mark.subprocess
def test_sweep_base_that_is_a_directory(tmp_path):
    (tmp_path / "base.yaml").mkdir()
    sweep = tmp_path / "s.yaml"
    sweep.write_text("name: s\nbase: base.yaml\ngrid:\n  duration_s: [300, 600]\n", encoding="utf-8")
    _one_line_error(*_cli("sweep", str(sweep), "--dry-run", "--out", str(tmp_path / "out")), "'base'", "is a directory")
