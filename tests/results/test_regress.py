"""``ballscrew regress`` on the shipped example suite (scenarios/regression) and on copies of it."""
from __future__ import annotations

import datetime as dt
import json
import shutil
from xml.etree import ElementTree as ET

import pytest
from ballscrew_cosim import __version__
from helpers import ROOT
from results_cli import ballscrew

pytestmark = [pytest.mark.slow, pytest.mark.dask]

SUITE = ROOT / "scenarios" / "regression"


def _junit(path):
    root = ET.parse(path).getroot()
    return {s.get("name"): s for s in root.findall("testsuite")}


@pytest.mark.parametrize("executor", [["--serial"], ["--workers", "2"]], ids=["serial", "dask-2-workers"])
def test_the_example_suite_is_inside_its_references(tmp_path, executor):
    proc = ballscrew("regress", str(SUITE), "--out", str(tmp_path / "out"), *executor)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    suites = _junit(tmp_path / "out" / "junit.xml")
    assert set(suites) == {"quick_nuh", "quick_uh"}
    for s in suites.values():
        assert int(s.get("tests")) > 50 and s.get("failures") == "0" and s.get("errors") == "0"
    summary = json.loads((tmp_path / "out" / "regress.json").read_text())
    assert summary["passed"] and summary["workers"] == (1 if executor == ["--serial"] else 2)
    html = (tmp_path / "out" / "regress.html").read_text()
    assert "2 of 2 scenarios inside the tolerances" in html


def _one_case_suite(tmp_path):
    """A copy of the example suite with quick_nuh only, as a YAML mapping."""
    (tmp_path / "reference").mkdir(parents=True)
    shutil.copytree(SUITE / "reference" / "quick_nuh", tmp_path / "reference" / "quick_nuh")
    shutil.copy(SUITE / "quick_nuh.yaml", tmp_path)
    (tmp_path / "suite.yaml").write_text("name: one\nscenarios: [quick_nuh.yaml]\nbackend: inprocess\n")
    return tmp_path / "suite.yaml"


def test_a_moved_reference_fails_with_the_quantity_named(tmp_path):
    suite = _one_case_suite(tmp_path / "suite")
    ref = tmp_path / "suite" / "reference" / "quick_nuh" / "summary.json"
    data = json.loads(ref.read_text())
    data["load_cases"][0]["preload_cold_N"] += 5.0        # default tolerance of *_N: 0.5 N
    ref.write_text(json.dumps(data))
    ts = tmp_path / "suite" / "reference" / "quick_nuh" / "timeseries.csv"
    lines = ts.read_text().splitlines()
    header = lines[0].split(",")
    col = header.index("T1_degC")
    row = lines[30].split(",")
    row[col] = str(float(row[col]) + 1.0)                 # a spike of 1 K in one sample at t = 145 s
    lines[30] = ",".join(row)
    ts.write_text("\n".join(lines) + "\n")
    proc = ballscrew("regress", str(suite), "--serial", "--out", str(tmp_path / "out"))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    cases = {c.get("name"): c for c in _junit(tmp_path / "out" / "junit.xml")["quick_nuh"].findall("testcase")}
    fail = cases["load_cases.1000N.preload_cold_N"].find("failure")
    assert fail is not None and f"reference: {data['load_cases'][0]['preload_cold_N']!r}" in fail.text
    # the 1 K spike in one reference sample is 10 s wide at its foot (samples every 5 s), wider than
    # the 2 s time tolerance: the window at that sample holds no point below base + 0.6 K, so the
    # candidate (without the spike) is outside there; the final value (sensors_degC.T1) did not move
    assert cases["timeseries.T1_degC"].find("failure") is not None
    assert cases["sensors_degC.T1"].find("failure") is None


def test_update_rebaselines_with_version_and_time(tmp_path):
    suite = _one_case_suite(tmp_path / "suite")
    before = dt.datetime.now(dt.UTC).replace(microsecond=0)
    proc = ballscrew("regress", str(suite), "--serial", "--update", "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    ref = tmp_path / "suite" / "reference" / "quick_nuh"
    baseline = json.loads((ref / "baseline.json").read_text())
    assert baseline["ballscrew_cosim"] == __version__
    assert before <= dt.datetime.fromisoformat(baseline["written_utc"]) <= dt.datetime.now(dt.UTC)
    ran = json.loads((tmp_path / "out" / "runs" / "quick_nuh" / "summary.json").read_text())
    assert json.loads((ref / "summary.json").read_text()) == ran
    # the run's page is in runs/ (a CI artifact), not in the reference (it changes with every run's wall time)
    assert (tmp_path / "out" / "runs" / "quick_nuh" / "report.html").is_file() and not (ref / "report.html").exists()
    assert ballscrew("regress", str(suite), "--serial", "--out", str(tmp_path / "out2")).returncode == 0


def test_a_missing_reference_exits_2_before_running(tmp_path):
    suite = _one_case_suite(tmp_path / "suite")
    shutil.rmtree(tmp_path / "suite" / "reference" / "quick_nuh")
    proc = ballscrew("regress", str(suite), "--serial", "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and "no reference results for quick_nuh" in proc.stderr and "--update" in proc.stderr
    assert not (tmp_path / "out" / "junit.xml").exists() and not (tmp_path / "out" / "runs").exists()


@pytest.mark.parametrize("text, words", [("name: x\nscenarios: [nope.yaml]\n", "'nope.yaml', which is not a file"),
                                         ("scenarios: [quick_nuh.yaml]\nbackend: gpu\n", "backend"),
                                         ("- 3\n", "a list must hold scenario file names")])
def test_a_bad_suite_file_exits_2(tmp_path, text, words):
    _one_case_suite(tmp_path)
    (tmp_path / "suite.yaml").write_text(text)
    proc = ballscrew("regress", str(tmp_path / "suite.yaml"), "--serial", "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and words in proc.stderr and "Traceback" not in proc.stderr
