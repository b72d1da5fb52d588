"""Running a sweep (serial executor, in this process): rows equal plain runs, resume, failures, table."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from ballscrew_cosim.run import run_scenario
from ballscrew_cosim.scenario import load_scenario
from ballscrew_cosim.sweep.config import load_sweep
from ballscrew_cosim.sweep.report import summary_rows
from ballscrew_cosim.sweep.run import run_sweep
from helpers.sweep import RESULT_COLUMNS, write_sweep

pytestmark = [pytest.mark.slow]

BODY = {"grid": {"operating_cycle.max_speed_rpm": [500, 1500], "rig.preload.force_N": [2500, 3000]}}


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """Four tiny runs, serial; the table and the sweep."""
    folder = tmp_path_factory.mktemp("sweep")
    sweep = load_sweep(write_sweep(folder, BODY))
    res = run_sweep(sweep, folder / "out", executor="serial", progress=False)
    return sweep, folder / "out", res


def test_every_row_equals_a_plain_run_of_the_resolved_scenario(swept, tmp_path):
    sweep, out, res = swept
    assert res["ran"] == 4 and res["ok"] == 4 and res["failed"] == 0
    table = pd.read_csv(out / "results.csv")
    assert len(table) == 4 * 2                    # one row per run and load case
    for run in sweep.runs[::3]:                   # the first and the last: both speeds, both preloads
        folder = out / "runs" / run.run_id
        assert not (folder / "plots").exists()
        plain = run_scenario(load_scenario(folder / "scenario.yaml"), tmp_path / run.run_id,
                             backend="inprocess", progress=False)
        expected = pd.DataFrame(summary_rows(plain))
        got = table[table["run_id"] == run.run_id].reset_index(drop=True)
        np.testing.assert_allclose(got[RESULT_COLUMNS].to_numpy(float), expected[RESULT_COLUMNS].to_numpy(float),
                                   rtol=1e-12, atol=0)
        assert got["operating_cycle.max_speed_rpm"].iloc[0] == run.values["operating_cycle.max_speed_rpm"]
        assert plain["load_cases"][0]["preload_cold_N"] != pytest.approx(0.0)
    # the preload axis reached the mechanics: more preload, more preload force in the cold drive
    cold = table[table["axial_load_N"] == 0].groupby("rig.preload.force_N")["preload_cold_N"].mean()
    assert cold[3000] > cold[2500]


def test_results_and_plots_written(swept):
    sweep, out, _ = swept
    summary = json.loads((out / "sweep_summary.json").read_text())
    assert summary["runs"] == 4 and summary["ok"] == 4
    names = sorted(p.name for p in (out / "plots").glob("*.png"))
    assert names == ["axis_operating_cycle_max_speed_rpm.png", "axis_rig_preload_force_N.png",
                     "map_operating_cycle_max_speed_rpm__rig_preload_force_N.png"]
    resolved = (out / "runs" / sweep.runs[0].run_id / "scenario.resolved.yaml").read_text()
    assert "rig: rig.yaml" in resolved
    table = pd.read_csv(out / "results.csv")
    assert list(table.columns[:7]) == ["combination", "run_id", "status", "message", "reused",
                                       "operating_cycle.max_speed_rpm", "rig.preload.force_N"]
    assert (table["status"] == "ok").all()
    np.testing.assert_allclose(table["preload_loss_N"], table["preload_cold_N"] - table["preload_warm_N"])


def test_parquet_equals_csv(swept):
    pytest.importorskip("pyarrow")
    _, out, _ = swept
    pq, csv = pd.read_parquet(out / "results.parquet"), pd.read_csv(out / "results.csv", keep_default_na=False)
    assert list(pq.columns) == list(csv.columns) and len(pq) == len(csv)
    np.testing.assert_allclose(pq["displacement_warm_um"], csv["displacement_warm_um"].astype(float), rtol=1e-9)


def test_resume_runs_only_the_missing_runs(swept, tmp_path):
    sweep, out, _ = swept
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    before = pd.read_csv(copy / "results.csv")
    missing = sweep.runs[2].run_id
    (copy / "runs" / missing / "summary.json").unlink()      # as if interrupted during this run
    seen = []
    res = run_sweep(load_sweep(sweep.path), copy, executor="serial", progress=False, on_result=seen.append)
    assert [s["run_id"] for s in seen] == [missing]
    assert res["ran"] == 1 and res["reused"] == 3
    after = pd.read_csv(copy / "results.csv")
    assert list(after["reused"]) == [r.run_id != missing for r in sweep.runs for _ in (0, 1)]
    cols = RESULT_COLUMNS + ["operating_cycle.max_speed_rpm", "rig.preload.force_N"]
    pd.testing.assert_frame_equal(after[cols], before[cols], check_exact=False, rtol=1e-12)


def test_a_failed_run_is_recorded_and_the_others_go_on(tmp_path, monkeypatch, capsys):
    import ballscrew_cosim.run as run_module
    from ballscrew_cosim.coupling.protocol import SolverFailure

    real = run_module.run_scenario

    def failing(scenario, out_dir, **kw):
        if scenario.ambient_degC == 30:
            raise SolverFailure("mechanical step 3: 50 iterations, residual 1.2e+01 N")
        return real(scenario, out_dir, **kw)

    monkeypatch.setattr(run_module, "run_scenario", failing)
    sweep = load_sweep(write_sweep(tmp_path, {"grid": {"ambient_degC": [20, 30]}}))
    res = run_sweep(sweep, tmp_path / "out", executor="serial", progress=False)
    assert res["ok"] == 1 and res["failed"] == 1
    table = pd.read_csv(tmp_path / "out" / "results.csv", keep_default_na=False)
    bad = table[table["ambient_degC"] == 30]
    assert list(bad["status"]) == ["solver_failure"] * 2 and list(bad["axial_load_N"]) == [0, 3000]
    assert bad["message"].str.contains("residual 1.2e+01 N", regex=False).all()
    assert (bad["displacement_warm_um"] == "").all()                      # empty, not made up
    assert (table[table["ambient_degC"] == 20]["status"] == "ok").all()
    failure = json.loads((tmp_path / "out" / "runs" / sweep.runs[1].run_id / "failure.json").read_text())
    assert failure["status"] == "solver_failure"
    # a resume retries the failed run only
    monkeypatch.setattr(run_module, "run_scenario", real)
    seen = []
    res = run_sweep(load_sweep(sweep.path), tmp_path / "out", executor="serial", progress=False, on_result=seen.append)
    assert [s["run_id"] for s in seen] == [sweep.runs[1].run_id] and res["failed"] == 0
