"""Sweep files: expansion of lists, ranges and samples; one message per mistake; nothing runs."""
from __future__ import annotations

import itertools

import pytest
from ballscrew_cosim.cli import main
from ballscrew_cosim.sweep.config import load_sweep
from ballscrew_rig import UserInputError, load_rig, load_yaml_mapping
from helpers.sweep import write_sweep


def test_grid_is_the_full_factorial_in_file_order(tmp_path):
    path = write_sweep(tmp_path, {"grid": {
        "operating_cycle.max_speed_rpm": [250, 500, 1000],
        "duration_s": {"start": 60, "stop": 180, "step": 60},
        "friction.source": ["stribeck_table", "steinert"]}})
    sweep = load_sweep(path)
    expected = list(itertools.product([250, 500, 1000], [60.0, 120.0, 180.0], ["stribeck_table", "steinert"]))
    got = [(r.values["operating_cycle.max_speed_rpm"], r.values["duration_s"], r.values["friction.source"])
           for r in sweep.runs]
    assert got == expected
    for r, (speed, duration, source) in zip(sweep.runs, expected):
        assert r.scenario.operating_cycle.max_speed_rpm == speed
        assert r.scenario.duration_s == duration
        assert r.scenario.friction.source == source
        assert r.scenario.outputs.plots is False          # the base asks for plots; a sweep run does not
    assert len({r.run_id for r in sweep.runs}) == len(sweep.runs)


def test_ranges_num_log_and_step(tmp_path):
    path = write_sweep(tmp_path, {"grid": {
        "ambient_degC": {"start": 10, "stop": 30, "num": 5},
        "operating_cycle.dwell_s": {"start": 0.1, "stop": 10, "num": 3, "spacing": "log"}}})
    values = [(r.values["ambient_degC"], r.values["operating_cycle.dwell_s"]) for r in load_sweep(path).runs]
    assert sorted({v[0] for v in values}) == [10.0, 15.0, 20.0, 25.0, 30.0]
    assert sorted({v[1] for v in values}) == pytest.approx([0.1, 1.0, 10.0], rel=1e-12)


@pytest.mark.parametrize("method,size", [("latin_hypercube", 7), ("sobol", 8)])
def test_samples_stay_in_bounds_are_reproducible_and_cross_the_grid(tmp_path, method, size):
    body = {"grid": {"coupling": [{"method": "nuh"}, {"method": "uh", "exchange_steps": 3}]},
            "sample": {"method": method, "size": size, "seed": 3, "axes": {
                "ambient_degC": {"low": 15, "high": 30},
                "mechanics.preload_N": {"low": 1000, "high": 4000, "spacing": "log"},
                "thermal.parameter_overrides.nut_screw_factor": {"low": 1, "high": 3, "integer": True},
                "friction.source": ["stribeck_table", "steinert", "olaru"]}}}
    a, b = load_sweep(write_sweep(tmp_path / "a", body)), load_sweep(write_sweep(tmp_path / "b", body))
    assert len(a.runs) == 2 * size
    assert [r.values for r in a.runs] == [r.values for r in b.runs]
    assert [r.run_id for r in a.runs] == [r.run_id for r in b.runs]
    for r in a.runs:
        v = r.values
        assert 15 <= v["ambient_degC"] <= 30 and 1000 <= v["mechanics.preload_N"] <= 4000
        assert v["thermal.parameter_overrides.nut_screw_factor"] in (1.0, 2.0, 3.0)
        assert r.scenario.thermal_parameters().nut_screw_factor == v["thermal.parameter_overrides.nut_screw_factor"]
        assert r.scenario.coupling.method == v["coupling"]["method"]
    if method == "latin_hypercube":      # one point per stratum of every axis
        amb = sorted(r.values["ambient_degC"] for r in a.runs[:size])
        assert [int((x - 15) / 15 * size) for x in amb] == list(range(size))


def test_rig_axis_writes_a_resolved_rig_with_its_source(tmp_path):
    path = write_sweep(tmp_path, {"grid": {"rig.preload.force_N": [1800, 3200],
                                           "rig.spindle.sections[1].outer_diameter_m": [0.040]}})
    sweep = load_sweep(path)
    for run, force in zip(sweep.runs, [1800, 3200]):
        rig_file = tmp_path / f"rig_{force}.yaml"
        rig_file.write_text(run.rig_text, encoding="utf-8")
        rig = load_rig(rig_file)
        assert rig.preload.force_N == force
        assert rig.sources["preload.force_N"] == f"sweep 'tiny': rig.preload.force_N = {force}"
        assert run.scenario.rig_data.preload.force_N == force
        raw = load_yaml_mapping(rig_file, "rig")
        assert raw["preload"]["spacer_length_m"]["source"].startswith("assumed")   # other sources kept


def _exit_and_message(path, capsys, *extra):
    code = main(["sweep", str(path), "--dry-run", "--out", str(path.parent / "out"), *extra])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


@pytest.mark.parametrize("body,words", [
    # a bad value: the message names the combination, its axis values, the key and what is allowed
    ({"grid": {"ambient_degC": [20, 25], "operating_cycle.max_speed_rpm": [500, 20000]}},
     ["combination 1", "operating_cycle.max_speed_rpm = 20000", "ambient_degC = 20", "at most 10000"]),
    ({"grid": {"operating_cycle.travel_length_mm": [100, 900]}},
     ["combination 1", "travel_length_mm = 900", "allowed: within"]),
    ({"grid": {"rig.preload.force_N": [2000, -1]}},
     ["combination 1", "rig.preload.force_N = -1", "preload.force_N", "greater than 0"]),
    ({"grid": {"friction.source": ["steinert", "magic"]}},
     ["combination 1", "'magic'", "'stribeck_table', 'steinert' or 'olaru'"]),
    # a bad key: named with the closest allowed one
    ({"grid": {"operating_cycle.max_sped_rpm": [500]}},
     ["grid.operating_cycle.max_sped_rpm", "Did you mean 'operating_cycle.max_speed_rpm'"]),
    ({"grid": {"rig.preload.forc_N": [1]}}, ["rig.preload.forc_N", "Did you mean 'force_N'"]),
    ({"grid": {"rig.preload": [1]}}, ["group of rig values", "rig.preload.force_N"]),
    ({"grid": {"name": ["a"]}}, ["'name' cannot be swept"]),
    ({"backend": "fmu", "grid": {"rig.preload.force_N": [2000]}}, ["backend 'fmu'", "mechanics.preload_N"]),
    ({"gird": {"duration_s": [60]}}, ["unknown key 'gird'", "Did you mean 'grid'"]),
    ({"grid": {"duration_s": {"start": 60, "stop": 120}}}, ["grid.duration_s", "exactly one of 'num'"]),
    ({"grid": {"duration_s": []}}, ["grid.duration_s", "empty list"]),
    ({"sample": {"method": "sobol", "size": 10, "axes": {"ambient_degC": {"low": 10, "high": 30}}}},
     ["sample.size", "power of 2"]),
    ({"sample": {"method": "latin_hypercube", "size": 4, "axes": {"ambient_degC": {"low": 30, "high": 10}}}},
     ["sample.axes.ambient_degC", "low < high"]),
    ({"fixed": {"duration_s": 60}}, ["no axis"]),
])
def test_mistakes_give_exit_2_and_one_message(tmp_path, capsys, body, words):
    code, err = _exit_and_message(write_sweep(tmp_path, body), capsys)
    assert code == 2, err
    assert err.startswith("error: sweep '") and err.count("\n") == 1
    for w in words:
        assert w in err, (w, err)
    assert not (tmp_path / "out").exists()        # nothing written, nothing run


def test_dry_run_writes_the_plan_only(tmp_path, capsys):
    path = write_sweep(tmp_path, {"grid": {"ambient_degC": [15, 25], "duration_s": [60, 120]}})
    code = main(["sweep", str(path), "--dry-run", "--out", str(tmp_path / "out")])
    assert code == 0 and "4 combinations" in capsys.readouterr().out
    plan = (tmp_path / "out" / "plan.csv").read_text().splitlines()
    assert plan[0] == "combination,run_id,ambient_degC,duration_s" and len(plan) == 5
    assert not (tmp_path / "out" / "runs").exists()


def test_same_resolved_scenario_same_run_id(tmp_path):
    a = load_sweep(write_sweep(tmp_path / "a", {"grid": {"ambient_degC": [20, 25.0]}}))
    b = load_sweep(write_sweep(tmp_path / "b", {"fixed": {"ambient_degC": 25},
                                                 "grid": {"operating_cycle.max_speed_rpm": [500.0, 600]}}, name="other"))
    # 25 and 25.0, and 500 (the base's value) written out: the same resolved scenario
    assert a.runs[1].run_id == b.runs[0].run_id
    assert a.runs[0].run_id not in {r.run_id for r in b.runs}
    with pytest.raises(UserInputError):
        load_sweep(tmp_path / "a" / "missing.yaml")
