"""``ballscrew compare`` as a user runs it: exit codes, table, JSON, JUnit and HTML."""
from __future__ import annotations

import json
import re
import shutil
from xml.etree import ElementTree as ET

import pytest
from results_cli import ballscrew

pytestmark = [pytest.mark.slow]


def _copy(src, dst):
    shutil.copytree(src, dst)
    return dst


def test_a_run_against_a_copy_of_itself_is_inside(run_folder, tmp_path):
    proc = ballscrew("compare", str(run_folder), str(_copy(run_folder, tmp_path / "copy")), "--json",
                     str(tmp_path / "c.json"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    data = json.loads((tmp_path / "c.json").read_text())
    assert data["passed"] and data["failures"] == 0
    keys = {r["key"] for r in data["results"]}
    # every load-case value, every final sensor and every sensor series is compared ...
    assert {"load_cases.1000N.displacement_warm_um", "load_cases.6000N.preload_cold_N", "sensors_degC.T18",
            "timeseries.T1_degC", "exchanges.preload_force_N"} <= keys
    assert "wall_time_s" not in keys          # ... and the volatile keys of tolerances.yaml's ignore are not
    assert re.search(r"^\d+ quantities, \d+ inside the tolerances, 0 outside", proc.stdout.splitlines()[-1])


def test_a_changed_run_is_outside_with_junit_and_html(run_folder, changed_folder, tmp_path):
    junit, page = tmp_path / "r.xml", tmp_path / "r.html"
    proc = ballscrew("compare", str(run_folder), str(changed_folder), "--junit", str(junit), "--html", str(page),
                     "--json", str(tmp_path / "r.json"))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    data = json.loads((tmp_path / "r.json").read_text())
    failing = {r["key"] for r in data["results"] if not r["passed"]}
    # 100 N more preload moves the preload far beyond 0.5 N; 10 % more nut heat moves T1 beyond 0.01 K
    assert {"load_cases.1000N.preload_cold_N", "sensors_degC.T1", "timeseries.T1_degC"} <= failing
    assert "duration_s" not in failing and "timeseries.spindle_speed_rad_s" not in failing   # the cycle did not change

    root = ET.parse(junit).getroot()
    cases = root.findall("./testsuite/testcase")
    assert len(cases) == data["quantities"]            # one test case per quantity
    failures = {c.get("name"): c.find("failure") for c in cases if c.find("failure") is not None}
    assert set(failures) == failing
    text = failures["load_cases.1000N.preload_cold_N"].text
    ref = next(r for r in data["results"] if r["key"] == "load_cases.1000N.preload_cold_N")
    assert f"reference: {ref['reference']!r}" in text and f"candidate: {ref['candidate']!r}" in text
    assert "tolerance: <= 0.5" in text                 # tolerances.yaml: "*_N": abs 0.5, rel 1e-4 of ~2100 N

    html = page.read_text()
    failing_series = [k for k in failing if k.startswith(("timeseries.", "exchanges."))]
    assert html.count("<img ") == len(failing_series)  # one overlay per failing series
    assert not re.search(r'(src|href)="(?!data:)', html)  # nothing loaded from anywhere


def test_tolerance_file_overrides_by_glob(run_folder, changed_folder, tmp_path):
    loose = tmp_path / "loose.yaml"
    loose.write_text('rules:\n  "*": {abs: 1.0e+6}\n')
    proc = ballscrew("compare", str(run_folder), str(changed_folder), "--tolerances", str(loose))
    assert proc.returncode == 0, proc.stdout
    only_preload = tmp_path / "p.yaml"
    only_preload.write_text('rules:\n  "*": {abs: 1.0e+6}\n  "preload_*_N": {abs: 0.5}\n')
    proc = ballscrew("compare", str(run_folder), str(changed_folder), "--tolerances", str(only_preload),
                     "--failures-only", "--json", str(tmp_path / "p.json"))
    assert proc.returncode == 1
    failing = {r["key"] for r in json.loads((tmp_path / "p.json").read_text())["results"] if not r["passed"]}
    # the glob matches the last part of the four load-case preloads and of the exchanges' preload series
    assert failing == {f"load_cases.{n}N.preload_{w}_N" for n in (1000, 6000) for w in ("cold", "warm")} | {
        "exchanges.preload_force_N"}


def _edit_summary(folder, edit):
    path = folder / "summary.json"
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))


@pytest.mark.parametrize("case, edit, words", [
    ("scenario", lambda d: d.update(scenario="other"), ["different scenarios", "'quick'", "'other'"]),
    ("missing", lambda d: d["sensors_degC"].pop("T7"), ["lacks 1 quantity", "sensors_degC.T7"]),
    ("load case", lambda d: d["load_cases"].pop(), ["load_cases.6000N.axial_load_N"]),
])
def test_mismatched_inputs_exit_2_naming_what_differs(run_folder, tmp_path, case, edit, words):
    cand = _copy(run_folder, tmp_path / "cand")
    _edit_summary(cand, edit)
    proc = ballscrew("compare", str(run_folder), str(cand), "--junit", str(tmp_path / "j.xml"))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    for w in words:
        assert w in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "j.xml").exists()   # nothing half-written


def test_unreadable_inputs_exit_2(run_folder, tmp_path):
    cand = _copy(run_folder, tmp_path / "cand")
    (cand / "summary.json").write_text("{not json")
    proc = ballscrew("compare", str(run_folder), str(cand))
    assert proc.returncode == 2 and "cannot be read as JSON" in proc.stderr and "Traceback" not in proc.stderr
    proc = ballscrew("compare", str(run_folder), str(run_folder / "timeseries.csv"))
    assert proc.returncode == 2 and "is a folder and candidate" in proc.stderr
    bad_csv = tmp_path / "t.csv"
    bad_csv.write_text("t,x\n0,1\n")
    proc = ballscrew("compare", str(bad_csv), str(bad_csv))
    assert proc.returncode == 2 and "no column 'time_s'" in proc.stderr


def test_two_csv_files(run_folder, changed_folder):
    proc = ballscrew("compare", str(run_folder / "timeseries.csv"), str(run_folder / "timeseries.csv"))
    assert proc.returncode == 0, proc.stderr
    proc = ballscrew("compare", str(run_folder / "timeseries.csv"), str(changed_folder / "timeseries.csv"),
                     "--failures-only")
    assert proc.returncode == 1 and "timeseries.T1_degC" in proc.stdout


def test_any_scenario_compares_runs_of_differently_named_scenarios(run_folder, tmp_path):
    cand = _copy(run_folder, tmp_path / "cand")
    _edit_summary(cand, lambda d: d.update(scenario="other"))
    proc = ballscrew("compare", str(run_folder), str(cand), "--any-scenario")
    assert proc.returncode == 0, proc.stdout + proc.stderr    # the same numbers; the name is not compared
