"""``report.html`` of a sweep from its folder: the page's tables hold results.csv's numbers exactly,
a failed run is named at the top, the plots are inline, nothing comes from the network.

The folder is made here in the layout of ``ballscrew sweep`` (:mod:`ballscrew_cosim.sweep.report`'s
docstring: results.csv, plan.csv, sweep_summary.json, sweep.resolved.yaml, plots/*.png), so the page
is tested apart from a sweep's run time."""
from __future__ import annotations

import json
import re

import pandas as pd
import pytest
import yaml
from ballscrew_cosim.results.sweep_page import write_sweep_report

AXIS = "operating_cycle.max_speed_rpm"


@pytest.fixture()
def sweep_folder(tmp_path):
    from matplotlib.figure import Figure

    out = tmp_path / "sweep"
    (out / "plots").mkdir(parents=True)
    rows = []
    for combination, (run_id, rpm) in enumerate((("aaa111", 250.0), ("bbb222", 500.0))):
        for load in (0.0, 3000.0):
            cold = 0.1 + load * 7.1e-4
            rows.append({"combination": combination, "run_id": run_id, "status": "ok", "message": "",
                         "reused": False, AXIS: rpm, "axial_load_N": load, "displacement_cold_um": cold,
                         "displacement_warm_um": cold + rpm / 3e3, "thermal_displacement_um": rpm / 3e3,
                         "preload_cold_N": 2500.0 - load / 3, "preload_warm_N": 2490.0 - load / 3,
                         "preload_loss_N": 10.0, "preload_loss_pct": 0.4 + load / 1e5, "T1_degC": 20 + rpm / 97,
                         "T2_degC": 21.0, "wall_time_s": 1.234567})
    pd.DataFrame(rows).to_csv(out / "results.csv", index=False)
    pd.DataFrame([{"combination": i, "run_id": r, AXIS: v} for i, (r, v) in enumerate((("aaa111", 250.0),
                                                                                     ("bbb222", 500.0)))]
                 ).to_csv(out / "plan.csv", index=False)
    (out / "sweep_summary.json").write_text(json.dumps({"sweep": "tiny", "combinations": 2, "runs": 2, "ran": 2,
                                                        "reused": 0, "ok": 2, "failed": 0, "workers": 1,
                                                        "wall_time_s": 3.5}))
    (out / "sweep.resolved.yaml").write_text(yaml.safe_dump({"name": "tiny", "base": "base.yaml",
                                                             "grid": {AXIS: [250, 500]}, "backend": "inprocess"}))
    fig = Figure(figsize=(4, 3))
    fig.subplots().plot([250, 500], [10, 12])
    fig.savefig(out / "plots" / f"axis_{AXIS}.png")
    return out


def test_sweep_report_shows_the_table_and_plots(sweep_folder):
    page = write_sweep_report(sweep_folder).read_text(encoding="utf-8")
    table = pd.read_csv(sweep_folder / "results.csv")
    assert 'id="failures">All 2 runs ok.' in page and "Sweep tiny" in page and "[250, 500]" in page
    results = page[page.index('<table class="results">'):]
    values = [float(v) for v in re.findall(r'data-value="([^"]+)"', results[:results.index("</table>")])]
    expected = table[["combination", AXIS, "axial_load_N", "displacement_cold_um",
                      "displacement_warm_um", "thermal_displacement_um", "preload_cold_N", "preload_warm_N",
                      "preload_loss_N", "preload_loss_pct", "T1_degC", "wall_time_s"]].to_numpy().ravel().tolist()
    assert values == expected and len(values) == 4 * 12   # every shown number, exactly (the repr of the float)
    assert "T2_degC" not in results                      # the other columns stay in results.csv
    pngs = list((sweep_folder / "plots").glob("*.png"))
    assert pngs and page.count('src="data:image/png;base64,') == len(pngs)
    assert "http" not in page.replace("http-equiv", "")   # nothing loaded from the network


def test_sweep_report_names_a_failed_run(sweep_folder, tmp_path):
    import shutil

    folder = shutil.copytree(sweep_folder, tmp_path / "copy")
    table = pd.read_csv(folder / "results.csv", keep_default_na=False, dtype={"status": str, "message": str})
    table.loc[table["combination"] == 1, ["status", "message"]] = ["solver_failure", "residual 3.2 N <b>"]
    table.to_csv(folder / "results.csv", index=False)
    page = write_sweep_report(folder).read_text(encoding="utf-8")
    assert "1 run(s) failed" in page and "combination 1" in page and "residual 3.2 N &lt;b&gt;" in page


def test_sweep_report_of_a_folder_without_results(tmp_path):
    from ballscrew_rig import UserInputError

    with pytest.raises(UserInputError, match="has no results.csv"):
        write_sweep_report(tmp_path)
    assert not (tmp_path / "report.html").exists()
