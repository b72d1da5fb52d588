"""The master's plumbing on tiny fake models (tests/helpers/fake_models.py): time grid, signals,
friction feedback, load cases, linear cost, result files and the atomic summary.

These do not test physics; the real models are tested in tests/fmu and the golden summaries.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers import ROOT
from helpers.scenarios import scenario_variant as variant
from helpers.fake_models import (FakeMechanicalModel, FakeMechanicalOptions, FakeThermalModel,
                                 fake_coupling_node_table)

from ballscrew_rig.friction_curve import FrictionCurve

from ballscrew_cosim import run as run_module
from ballscrew_cosim.coupling.inprocess import ConstantTemperatureThermal, InProcessMechanical, InProcessThermal
from ballscrew_cosim.coupling.master import run_coupling
from ballscrew_cosim.coupling.protocol import time_grid
from ballscrew_cosim.coupling.sides import INPROCESS
from ballscrew_cosim.scenario import load_scenario


@pytest.fixture()
def quick():
    return load_scenario(ROOT / "scenarios" / "quick.yaml")


def fake_sides(scenario):
    model = FakeThermalModel(time_increment_s=scenario.thermal.time_increment_s,
                             initial_temperature_K=scenario.initial_temperature_K)
    thermal = InProcessThermal(model, scenario.cycle())
    options = FakeMechanicalOptions(friction_model=scenario.friction.source, friction_scaling=scenario.friction.scaling)
    mechanical = InProcessMechanical(FakeMechanicalModel(options=options), scenario.initial_temperature_K)
    return thermal, mechanical


class Spy:
    """Wraps a side and records every call (to check what the master fed it)."""

    def __init__(self, inner):
        self.inner = inner
        self.calls = []

    def __getattr__(self, name):
        attr = getattr(self.inner, name)
        if not callable(attr):
            return attr

        def wrapper(*args, **kwargs):
            self.calls.append((name, args))
            return attr(*args, **kwargs)

        return wrapper


def test_time_grid_covers_duration_with_increments():
    chunks = time_grid(300.0, 7, 1.0)
    assert len(chunks) == 7
    assert math.isclose(sum(map(sum, chunks)), 300.0, rel_tol=1e-12)
    assert all(0 < h <= 1.0 + 1e-9 for chunk in chunks for h in chunk)
    for k, chunk in enumerate(chunks):   # each chunk ends exactly at its exchange time
        assert math.isclose(sum(chunk), 300.0 / 7, rel_tol=1e-12)


def test_measured_curve_feeds_the_table_torque_every_increment(quick):
    """Unscaled Stribeck table: the thermal side gets the measured curve and the ambient only, and
    every increment's torque is the table at the increment's |speed| (the table itself, an
    independent evaluation through StribeckTable.torque_Nm_at; exact, as the curve's speeds are the
    table's breakpoints refined)."""
    thermal, mechanical = fake_sides(quick)
    spy = Spy(thermal)
    run_coupling(quick, spy, mechanical)
    table = quick.rig_data.stribeck_table
    inputs = [args for name, args in spy.calls if name == "set_inputs"]
    assert len(inputs) == 1  # NUH: one interval
    curve, ambient = inputs[0]
    assert isinstance(curve, FrictionCurve) and ambient == quick.ambient_K
    assert np.array_equal(curve.torques_Nm, table.torque_Nm_at(curve.speeds_rad_s))
    calls = spy.inner._model.simulate_calls
    assert len(calls) == 300  # 300 s in increments of 1 s
    cycle = quick.cycle()
    for t, h, torque in calls[::37]:
        speed = (cycle.angle_travelled(t + h) - cycle.angle_travelled(t)) / h
        assert math.isclose(torque, table.torque_Nm_at(speed), rel_tol=1e-12)


def test_thermal_side_is_stepped_in_whole_increments_up_to_each_record(quick):
    """The chunks of ThermalSide.step: whole thermal increments from each exchange time, ending at
    each record time (record_every_s = 5 s) and at each exchange (here 300 s / 7, not on the 1 s
    grid): their sum is the duration and the recorder samples where a chunk ends."""
    scenario = variant(quick, coupling__method="uh", coupling__exchange_steps=7)
    thermal, mechanical = fake_sides(scenario)
    spy = Spy(thermal)
    result = run_coupling(scenario, spy, mechanical)
    steps = [args for name, args in spy.calls if name == "step"]
    assert math.isclose(sum(h for _, h in steps), 300.0, rel_tol=1e-12)
    times = [row["time_s"] for row in result.recorder.rows]
    # a row at the first increment end at or after each multiple of 5 s (increments run from the exchange times)
    assert len(times) == 61 and all(5.0 * i - 1e-9 <= t < 5.0 * i + 1.0 for i, t in enumerate(times))
    exchanges = [300.0 * k / 7 for k in range(8)]
    for t, h in steps:  # a chunk ends at a record time or at an exchange ...
        assert min(abs(np.array(times + exchanges) - (t + h))) < 1e-9
        k = max(i for i, x in enumerate(exchanges) if x <= t + 1e-9)  # ... and spans whole increments
        n = (t + h - exchanges[k]) / 1.0  # from its interval's start, unless it ends the interval
        assert abs(n - round(n)) < 1e-9 or abs(t + h - exchanges[k + 1]) < 1e-9


def test_friction_curve_goes_back_each_exchange(quick):
    """With feedback (scaled table) interval k is fed the curve of exchange k (k = 0: cold)."""
    scenario = variant(quick, friction__scaling="steinert", coupling__method="uh", coupling__exchange_steps=5)
    thermal, mechanical = fake_sides(scenario)
    spy, mech = Spy(thermal), Spy(mechanical)
    result = run_coupling(scenario, spy, mech)
    fed = [args[0] for name, args in spy.calls if name == "set_inputs"]
    # the mechanical results in solve order: cold friction case first, then one per exchange
    states = [r for r in result.recorder.exchanges]
    assert len(fed) == 5 and len(states) == 6  # cold + 5
    curves = [c.torques_Nm for c in fed]
    model = mechanical._model
    for k in range(5):  # fake: measured table * preload / 2000 N of exchange k
        expected = model.measured.torques_Nm * states[k]["preload_force_N"] / 2000.0
        assert np.allclose(curves[k], expected, rtol=1e-12)
    assert not np.allclose(curves[-1], curves[0])


def test_sensor_holder_is_the_mean_of_T3_and_T4(quick):
    """Cold: the holder at the initial temperature; at every exchange and warm: (T3 + T4) / 2 of
    the thermal outputs (thesis §3.2, support nut)."""
    thermal, mechanical = fake_sides(quick)
    mech = Spy(mechanical)
    run_coupling(quick, thermal, mech)
    holders = [args[4] for name, args in mech.calls if name == "set_inputs"]
    out = thermal.outputs()
    assert holders[0] == quick.initial_temperature_K
    assert holders[-1] == 0.5 * (out["T3"] + out["T4"])


def test_cost_is_linear_in_exchanges(quick):
    solves = {}
    for n in (1, 5, 20):
        scenario = variant(quick, coupling__method="uh", coupling__exchange_steps=n)
        solves[n] = run_coupling(scenario, *fake_sides(scenario)).mechanical_solves
    assert solves[5] - solves[1] == 4
    assert solves[20] - solves[1] == 19


def test_load_cases_cold_and_warm(quick):
    thermal, mechanical = fake_sides(quick)
    mech = Spy(mechanical)
    result = run_coupling(quick, thermal, mech)
    loads = [lc.axial_load_N for lc in result.load_cases]
    assert loads == [1000.0, 6000.0]
    cycle = quick.cycle()
    start, end = cycle.nut_position(0.0), cycle.nut_position(quick.duration_s)
    assert result.load_case_nut_positions_m == (start, end)  # default: where the nut stands
    positions = {args[1]: args[3] for name, args in mech.calls if name == "set_inputs"}
    assert positions[1000.0] == positions[6000.0] == end  # the last solves: warm, where the cycle ends
    for lc in result.load_cases:
        # fake model: 2 nm/N plus 1.5 um/K of nut-minus-spindle temperature (+1 nm/m position)
        assert math.isclose(lc.cold.displacement_m, 2e-9 * lc.axial_load_N + 1e-9 * start, rel_tol=1e-12)
        assert lc.warm.displacement_m > lc.cold.displacement_m
    assert set(result.travel_positions) == {"start", "middle", "end"}


def test_load_case_position_key(quick):
    """``load_cases.nut_position_m`` moves cold and warm load cases alike (fake: +1 nm per m)."""
    lo, _ = quick.cycle().position_range_m()
    scenario = variant(quick, load_cases__nut_position_m=lo)
    result = run_coupling(scenario, *fake_sides(scenario))
    assert result.load_case_nut_positions_m == (lo, lo)
    for lc in result.load_cases:
        assert math.isclose(lc.cold.displacement_m, 2e-9 * lc.axial_load_N + 1e-9 * lo, rel_tol=1e-12)


def test_constant_temperatures_reach_the_mechanics(quick):
    scenario = variant(quick, thermal__constant_temperatures_degC={"nut": 25.0, "spindle": 21.0})
    counts = {k: len(v) for k, v in fake_coupling_node_table().items()}
    thermal = ConstantTemperatureThermal(counts, {"nut": 298.15, "spindle": 294.15}, scenario.initial_temperature_K)
    mech = Spy(InProcessMechanical(FakeMechanicalModel(), scenario.initial_temperature_K))
    result = run_coupling(scenario, thermal, mech)
    temps = [args[0] for name, args in mech.calls if name == "set_inputs"]
    assert np.all(temps[0]["nut"] == scenario.initial_temperature_K)  # cold
    assert np.all(temps[-1]["nut"] == 298.15) and np.all(temps[-1]["spindle"] == 294.15)
    assert np.all(temps[-1]["counternut"] == scenario.initial_temperature_K)
    lc = result.load_cases[0]
    # 1.5 um/K times 4 K, and 1 nm/m of the move from the cold to the warm test position
    cold_z, warm_z = result.load_case_nut_positions_m
    assert math.isclose(lc.warm.displacement_m - lc.cold.displacement_m, 1.5e-6 * 4.0 + 1e-9 * (warm_z - cold_z),
                        rel_tol=1e-9)


@pytest.fixture()
def fake_run(monkeypatch):
    def make(scenario, backend):
        thermal, mechanical = fake_sides(scenario)
        return thermal, mechanical, {"coupling_nodes": fake_coupling_node_table(), "versions": {}}

    monkeypatch.setattr(run_module, "make_sides", make)


@pytest.mark.slow
def test_run_scenario_writes_every_result_file(quick, tmp_path, fake_run):
    scenario = variant(quick, outputs__plots=True, outputs__gif__enabled=True, outputs__gif__frame_interval_s=60.0)
    summary = run_module.run_scenario(scenario, tmp_path, backend=INPROCESS, progress=False)
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == summary
    for key in ("scenario", "coupling", "exchange_steps", "load_cases", "sensors_degC", "nut_friction_torque_Nm",
                "heat_flows_W", "energy_balance_error", "wall_time_s"):
        assert key in summary
    assert set(summary["load_cases"][0]) == {"axial_load_N", "nut_load_N", "displacement_cold_um",
                                             "displacement_warm_um", "sensor_displacement_cold_um",
                                             "sensor_displacement_warm_um", "spindle_windup_cold_um",
                                             "spindle_windup_warm_um", "preload_cold_N", "preload_warm_N"}
    cold, warm = scenario.load_case_nut_positions_m
    assert summary["load_case_nut_positions_m"] == {"cold": cold, "warm": warm}
    assert list(summary["sensors_degC"]) == [f"T{i}" for i in range(1, 19)]
    import pandas as pd

    ts = pd.read_csv(tmp_path / "timeseries.csv")
    assert ts["time_s"].iloc[0] == 0.0 and ts["time_s"].iloc[-1] == 300.0
    assert len(ts) == 61  # every 5 s
    assert "T18_degC" in ts.columns
    for name in ("sensors", "temperature_along_axis", "displacement_vs_load", "contact_pressure_cold_warm",
                 "friction_torque", "contact_pressure_travel"):
        assert (tmp_path / "plots" / f"{name}.png").stat().st_size > 5000
    assert (tmp_path / "plots" / "temperature_field.gif").stat().st_size > 5000
    import yaml

    resolved = yaml.safe_load((tmp_path / "scenario.resolved.yaml").read_text())
    assert resolved["name"] == "quick" and "ballscrew_cosim" in resolved["versions"]


def test_interrupted_run_leaves_the_previous_folder(quick, tmp_path, fake_run, monkeypatch):
    """An interrupted run writes nothing into ``out``: it keeps the previous run's files."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"previous": true}')

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_module.Path, "write_text", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_module.run_scenario(quick, out, backend=INPROCESS, progress=False)
    assert [p.name for p in out.iterdir()] == ["summary.json"]
    assert (out / "summary.json").read_text() == '{"previous": true}'
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]  # the staging folder is gone


def test_solver_failure_is_reported(quick, tmp_path, monkeypatch):
    class Diverging(FakeMechanicalModel):
        def solve(self, *args, **kwargs):
            res = super().solve(*args, **kwargs)
            res.displacement_m = float("nan")
            return res

    def make(scenario, backend):
        thermal, _ = fake_sides(scenario)
        mech = InProcessMechanical(Diverging(), scenario.initial_temperature_K)
        return thermal, mech, {"coupling_nodes": fake_coupling_node_table(), "versions": {}}

    monkeypatch.setattr(run_module, "make_sides", make)
    with pytest.raises(run_module.SolverFailure, match="non-finite"):
        run_module.run_scenario(quick, tmp_path, backend=INPROCESS, progress=False)
    assert not (tmp_path / "summary.json").exists()
