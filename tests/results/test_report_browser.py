"""``report.html`` in a real browser: headless Chromium opens the page from disk; the rendered tables
hold summary.json's numbers, every image has loaded with a non-zero size, no console error, the
page fits 1280 px without horizontal scrolling; a screenshot is taken."""
from __future__ import annotations

import json
import math
import shutil

import pytest
from ballscrew_cosim.results.report import number_text
from results_browser import PageSession, chromium
from results_cli import ballscrew

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

needs_chromium = pytest.mark.skipif(chromium() is None, reason="chromium is not installed (Debian package 'chromium'; "
                                                              ".ci/run installs it when it runs as root)")

PAGE_STATE = """(async () => {
  await Promise.all([...document.images].map(i => i.decode().catch(() => null)));
  const tables = {};
  for (const t of document.querySelectorAll('table')) {
    tables[t.className] = [...t.querySelectorAll('tbody tr')].map(
      r => [...r.cells].map(c => ({text: c.textContent, value: c.dataset.value === undefined ? null : c.dataset.value})));
  }
  const box = document.getElementById('warnings');
  return {
    images: [...document.images].map(i => ({alt: i.alt, complete: i.complete, w: i.naturalWidth, h: i.naturalHeight,
                                            shown: i.getBoundingClientRect().width, scheme: i.src.slice(0, 5)})),
    tables, scrollWidth: document.documentElement.scrollWidth, clientWidth: document.documentElement.clientWidth,
    warnings: box ? box.textContent : null, warningsTop: box ? box.getBoundingClientRect().top : null,
    firstSectionTop: document.querySelector('h2').getBoundingClientRect().top,
  };
})()"""


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    with PageSession(tmp_path_factory.mktemp("chromium-profile"), width=1280) as session:
        yield session


def _shown_number(text: str, key: str, value: float) -> None:
    """The displayed text is ``value`` rounded as report.number_text rounds it (within half its last digit)."""
    assert text == number_text(key, value)
    decimals = len(text.split(".")[1]) if "." in text and "e" not in text else 6
    assert abs(float(text) - value) <= 0.5 * 10 ** -decimals * max(1.0, abs(value) if "e" in text else 1.0)


def _check_mapping_table(rows, values: dict, unit_key: str) -> None:
    assert [r[0]["text"] for r in rows] == list(values)
    for row, (name, value) in zip(rows, values.items()):
        assert float(row[1]["value"]) == value                # exact: data-value is the repr of the float
        _shown_number(row[1]["text"], unit_key, value)


def _check_page(state: dict, summary: dict, figures: bool = True) -> None:
    """``figures``: the page has images (else it has none: a run with ``outputs.plots: false``)."""
    assert bool(state["images"]) == figures, state["images"]
    for img in state["images"]:   # loaded, decoded, non-zero size, inline (data: URI)
        assert img["complete"] and img["w"] > 0 and img["h"] > 0 and img["shown"] > 0, img
        assert img["scheme"] == "data:", img
    assert state["scrollWidth"] <= state["clientWidth"] <= 1280      # no horizontal scrolling at 1280 px
    assert state["warningsTop"] < state["firstSectionTop"]           # the warnings box is at the top

    rows = state["tables"]["load-cases"]
    loads = [c["axial_load_N"] for c in summary["load_cases"]]
    by_key = {r[0]["text"]: r[1:] for r in rows}
    for i, case in enumerate(summary["load_cases"]):
        assert case["axial_load_N"] == loads[i]
        for key, value in case.items():
            if isinstance(value, list):
                named = {f"{key}[{j}]": v for j, v in enumerate(value)}
            elif isinstance(value, dict):
                named = {f"{key}.{part}": v for part, v in value.items()}
            else:
                named = {key: value}
            for name, v in named.items():
                cell = by_key[name][i]
                assert float(cell["value"]) == v, (name, cell)
                _shown_number(cell["text"], key, v)
    _check_mapping_table(state["tables"]["sensors"], summary["sensors_degC"], "_degC")
    _check_mapping_table(state["tables"]["heat-flows"], summary["heat_flows_W"], "_W")
    energy = {r[0]["text"]: r[1] for r in state["tables"]["energy"]}
    assert float(energy["energy_balance_error"]["value"]) == summary["energy_balance_error"]
    run = {r[0]["text"]: r[1] for r in state["tables"]["run"]}
    assert float(run["wall_time_s"]["value"]) == summary["wall_time_s"]


@needs_chromium
def test_report_of_a_run_in_chromium(run_folder, browser, tmp_path):
    folder = shutil.copytree(run_folder, tmp_path / "run")
    proc = ballscrew("report", str(folder))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((folder / "summary.json").read_text())
    shot = tmp_path / "report.png"
    result = browser.open(folder / "report.html", PAGE_STATE, screenshot=shot)
    assert result["errors"] == [] and result["exception"] is None
    state = result["value"]
    _check_page(state, summary)
    # every PNG the run drew (sensors, displacement, axis, pressures, friction) + the energy figure
    assert len(state["images"]) == len(list((folder / "plots").glob("*.png"))) + 1 == 7
    assert "No warnings" in state["warnings"]
    assert shot.stat().st_size > 10_000 and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@needs_chromium
def test_report_with_warnings_and_a_band(run_folder, browser, tmp_path):
    folder = shutil.copytree(run_folder, tmp_path / "run")
    shutil.rmtree(folder / "plots")                 # a run with plots whose PNGs are not in its folder
    path = folder / "summary.json"
    summary = json.loads(path.read_text())
    summary["warnings"] = ["test warning: the band is wide <b>here</b>"]
    for case in summary["load_cases"]:
        w = case["displacement_warm_um"]
        case["displacement_warm_um_band"] = [w - 0.25, w + 0.25]
        case["displacement_warm_um_sigma"] = 0.125
        # as uncertainty.prediction_bands writes them: the band's parts, a mapping per quantity
        case["displacement_warm_um_sigma_parts"] = {"calibration": 0.036, "nut_temperature": 0.125,
                                                    "spindle_temperature": 0.313, "load_test_position": 0.14}
    summary["uncertainty"] = {"sigma": 2, "warnings": []}
    path.write_text(json.dumps(summary))
    proc = ballscrew("report", str(folder))
    assert proc.returncode == 0, proc.stderr
    result = browser.open(folder / "report.html", PAGE_STATE)
    assert result["errors"] == [] and result["exception"] is None
    state = result["value"]
    _check_page(state, summary)
    assert "1 warning(s)" in state["warnings"] and "<b>here</b>" in state["warnings"]   # escaped, shown as text
    assert len(state["images"]) == 3   # no plots/: the report draws sensors, displacement (with the band), energy
    assert not math.isnan(float(state["tables"]["load-cases"][-2][1]["value"]))


@needs_chromium
def test_report_of_a_run_without_plots(run_folder, browser, tmp_path):
    """``outputs.plots: false``: the page has its tables and no figure (none drawn, none embedded),
    says so above the first section, and still fits the window without errors."""
    import yaml

    folder = shutil.copytree(run_folder, tmp_path / "run")
    shutil.rmtree(folder / "plots")
    resolved = yaml.safe_load((folder / "scenario.resolved.yaml").read_text())
    resolved["outputs"]["plots"] = False
    (folder / "scenario.resolved.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False))
    proc = ballscrew("report", str(folder))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((folder / "summary.json").read_text())
    result = browser.open(folder / "report.html", PAGE_STATE)
    assert result["errors"] == [] and result["exception"] is None
    _check_page(result["value"], summary, figures=False)
    page = (folder / "report.html").read_text()
    assert page.index('id="no-figures"') < page.index("<h2>") and "<svg" not in page


def test_report_of_a_folder_without_summary_exits_2(tmp_path):
    proc = ballscrew("report", str(tmp_path))
    assert proc.returncode == 2 and "summary.json" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "report.html").exists()


@needs_chromium
def test_the_browser_check_sees_a_broken_page(run_folder, browser, tmp_path):
    """Negative control: the checks above can fail. A report with an image from the network (refused
    by the page's Content-Security-Policy) and a too-wide block gives a console error, an image of
    zero size and horizontal scrolling."""
    folder = shutil.copytree(run_folder, tmp_path / "run")
    ballscrew("report", str(folder))
    page = folder / "report.html"
    page.write_text(page.read_text().replace("<h2>", '<img src="http://127.0.0.1:9/x.png" alt="remote">'
                                             '<div style="width:2000px">wide</div><h2>', 1))
    result = browser.open(page, PAGE_STATE)
    assert any("Content Security Policy" in e or "img-src" in e for e in result["errors"]), result["errors"]
    remote = next(i for i in result["value"]["images"] if i["alt"] == "remote")
    assert remote["w"] == 0
    assert result["value"]["scrollWidth"] > result["value"]["clientWidth"]
