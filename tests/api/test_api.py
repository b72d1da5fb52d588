"""The Python API against the CLI it replaces: scenario changes fail with the CLI's messages, a run
from Python and one from ``ballscrew run`` are the same files, results read back are equal, the
summary's typed fields cover summary.json, figures come without pyplot."""
from __future__ import annotations

import filecmp
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import ballscrew_cosim as bc
import pytest
import yaml
from ballscrew_cosim.results.run_result import RunSummary
from helpers import ROOT

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

QUICK = ROOT / "scenarios" / "quick.yaml"


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``ballscrew`` as a user runs it."""
    return subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", *args], capture_output=True, text=True, check=False,
                          cwd=cwd, timeout=600)


def files_of(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


@pytest.fixture(scope="module")
def cli_folder(tmp_path_factory) -> Path:
    """quick.yaml with plots, run by ``ballscrew run`` (in-process backend)."""
    tmp = tmp_path_factory.mktemp("cli")
    doc = yaml.safe_load(QUICK.read_text())
    doc["outputs"]["plots"] = True
    scenario = tmp / "quick.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    proc = cli("run", str(scenario), "--backend", "inprocess", "--no-progress", "--out", str(tmp / "out"))
    assert proc.returncode == 0, proc.stderr
    (tmp / "stdout.txt").write_text(proc.stdout)
    return tmp / "out"


# -- scenarios ---------------------------------------------------------------------------------------

BAD_CHANGES = [
    ({"operating_cycle.max_speed_rpm": -5}, {"operating_cycle": {"max_speed_rpm": -5}}),
    ({"operating_cycle.max_sped_rpm": 500}, {"operating_cycle": {"max_sped_rpm": 500}}),
    ({"duration": 600}, {"duration": 600}),
    ({"coupling.algorithm": "uh"}, {"coupling": {"method": "uh"}}),   # needs exchange_steps
    ({"operating_cycle": {"travel_length_mm": 5000}}, {"operating_cycle": {"travel_length_mm": 5000}}),
    ({"duration_s": True}, {"duration_s": True}),
    ({"rig": "no_such_rig.yaml"}, {"rig": "no_such_rig.yaml"}),
]


@pytest.mark.parametrize("change, in_file", BAD_CHANGES, ids=lambda v: json.dumps(v)[:40])
def test_a_bad_change_raises_what_validate_prints_for_the_file(tmp_path, change, in_file):
    """Reference: ``ballscrew validate`` on the file with the same mistake (stderr is "error: " + message)."""
    path = tmp_path / "s.yaml"
    doc = yaml.safe_load(QUICK.read_text())
    path.write_text(yaml.safe_dump(doc))
    scenario = bc.Scenario.from_file(str(path))
    with pytest.raises(bc.UserInputError) as raised:
        scenario.with_changes(**change)
    for key, value in in_file.items():
        doc[key] = {**doc[key], **value} if isinstance(value, dict) else value
    path.write_text(yaml.safe_dump(doc))
    proc = cli("validate", str(path))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"error: {raised.value}"


def test_changes_apply_as_the_file_would_and_leave_the_scenario_alone():
    scenario = bc.load_scenario(QUICK)
    dotted = scenario.with_changes(duration_s=600, **{"operating_cycle.max_speed_rpm": 1000})
    nested = scenario.with_changes(duration_s=600, operating_cycle={"max_speed_rpm": 1000})
    doc = yaml.safe_load(QUICK.read_text())
    doc["duration_s"], doc["operating_cycle"]["max_speed_rpm"] = 600, 1000
    from_dict = bc.scenario_from_dict(doc, base_dir=QUICK.parent)
    assert dotted.model_dump() == nested.model_dump() == from_dict.model_dump()
    assert dotted.operating_cycle.travel_length_mm == 300          # the section's other keys kept
    assert scenario.duration_s == 300 and scenario.operating_cycle.max_speed_rpm == 500
    assert scenario.with_changes().model_dump() == scenario.model_dump()
    uh = scenario.with_changes(**{"coupling.algorithm": "uh", "coupling.exchange_steps": 4})   # file key: method
    assert (uh.coupling.algorithm, uh.exchange_steps) == ("uh", 4)
    assert uh.with_changes(**{"coupling.method": "iterative"}).coupling.algorithm == "iterative"


def test_scenario_from_dict_resolves_paths_against_base_dir(tmp_path):
    doc = yaml.safe_load(QUICK.read_text())
    from ballscrew_rig import default_rig_path

    doc["rig"] = os.path.relpath(default_rig_path(), ROOT / "scenarios")     # ../rig_src/.../wzl_test_rig.yaml
    assert bc.scenario_from_dict(doc, base_dir=ROOT / "scenarios").rig_path == default_rig_path()
    with pytest.raises(bc.UserInputError, match=r"^scenario: key 'rig' has value '\.\./rig_src"):
        bc.scenario_from_dict(doc, base_dir=tmp_path)
    with pytest.raises(bc.UserInputError, match="allowed: a mapping"):
        bc.scenario_from_dict([doc])


# -- one code path -----------------------------------------------------------------------------------

def test_ballscrew_run_prints_the_summary_of_its_folder(cli_folder):
    from ballscrew_cosim.run import summary_text

    summary = json.loads((cli_folder / "summary.json").read_text())
    lines = (cli_folder.parent / "stdout.txt").read_text().splitlines()
    assert lines[:-1] == summary_text(summary).splitlines()
    assert lines[-1] == f"results in {cli_folder}/  (wall time {summary['wall_time_s']:.1f} s)"
    assert files_of(cli_folder) == sorted(["exchanges.csv", "report.html", "scenario.resolved.yaml", "summary.json",
                                           "timeseries.csv"] + [f"plots/{p}.png" for p in (
                                               "contact_pressure_cold_warm", "contact_pressure_travel",
                                               "displacement_vs_load", "friction_torque", "sensors",
                                               "temperature_along_axis")])


def test_a_folder_read_back_and_written_again_is_the_same_files(cli_folder, tmp_path):
    result = bc.RunResult.from_folder(cli_folder)
    out = result.to_folder(tmp_path / "again")
    assert files_of(out) == files_of(cli_folder)
    for name in files_of(cli_folder):   # byte for byte, report.html included
        assert filecmp.cmp(cli_folder / name, out / name, shallow=False), name


def test_report_in_the_run_folder_is_the_report_of_its_files(cli_folder, tmp_path):
    """The page written before the atomic rename is the one ``ballscrew report`` writes from the folder."""
    import shutil

    copy = shutil.copytree(cli_folder, tmp_path / "copy")
    (copy / "report.html").unlink()
    assert cli("report", str(copy)).returncode == 0
    assert (copy / "report.html").read_bytes() == (cli_folder / "report.html").read_bytes()


def test_simulate_in_memory_then_to_folder_is_simulate_into_out(tmp_path):
    scenario = bc.load_scenario(QUICK)
    direct = bc.simulate(scenario, backend="inprocess", out=tmp_path / "direct")
    later = bc.simulate(scenario, backend="inprocess")
    assert not (tmp_path / "later").exists()
    later.to_folder(tmp_path / "later")
    assert files_of(tmp_path / "direct") == files_of(tmp_path / "later")
    for name in ("timeseries.csv", "exchanges.csv", "scenario.resolved.yaml"):
        assert filecmp.cmp(tmp_path / "direct" / name, tmp_path / "later" / name, shallow=False), name
    a, b = (json.loads((tmp_path / f / "summary.json").read_text()) for f in ("direct", "later"))
    assert a.pop("wall_time_s") > 0 and b.pop("wall_time_s") > 0
    assert a == b
    assert json.loads((tmp_path / "direct" / "summary.json").read_text()) == direct.summary.to_dict()


@pytest.fixture(scope="module")
def rerun_folder(cli_folder, tmp_path_factory) -> Path:
    """quick.yaml as shipped (``outputs.plots: false``) run by ``ballscrew run`` into a copy of
    :func:`cli_folder` (a previous run's folder, with a report and plots)."""
    import shutil

    out = shutil.copytree(cli_folder, tmp_path_factory.mktemp("rerun") / "out")
    proc = cli("run", str(QUICK), "--backend", "inprocess", "--no-progress", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return out


def test_a_rerun_replaces_a_folder_that_holds_a_report(rerun_folder):
    assert not (rerun_folder / "plots").exists() and (rerun_folder / "report.html").is_file()   # quick.yaml: no plots


def test_a_run_without_plots_has_a_page_without_figures(rerun_folder, tmp_path):
    """``outputs.plots: false``: no figure drawn for the page either (half the time of a short run),
    and the page says so; it is still the page ``ballscrew report`` writes from the folder."""
    import shutil

    page = (rerun_folder / "report.html").read_text()
    assert "<img" not in page and 'id="no-figures"' in page
    for cls in ("scenario", "load-cases", "sensors", "heat-flows", "energy", "friction", "run", "versions"):
        assert f'<table class="{cls}">' in page, cls
    summary = json.loads((rerun_folder / "summary.json").read_text())
    assert f'data-value="{summary["wall_time_s"]!r}"' in page
    copy = shutil.copytree(rerun_folder, tmp_path / "copy")
    (copy / "report.html").unlink()
    assert cli("report", str(copy)).returncode == 0
    assert (copy / "report.html").read_bytes() == (rerun_folder / "report.html").read_bytes()


def test_simulate_restores_the_callers_sigint_handler():
    def mine(signum, frame):
        raise AssertionError("not called")

    previous = signal.signal(signal.SIGINT, mine)
    try:
        bc.simulate(bc.load_scenario(QUICK).with_changes(duration_s=20, **{"outputs.record_every_s": 5}),
                    backend="inprocess")
        assert signal.getsignal(signal.SIGINT) is mine
    finally:
        signal.signal(signal.SIGINT, previous)


# -- the result --------------------------------------------------------------------------------------

def test_summary_fields_are_the_keys_of_summary_json(cli_folder):
    summary = json.loads((cli_folder / "summary.json").read_text())
    fields = [f for f in RunSummary.__dataclass_fields__ if f != "_data"]
    assert set(fields) == set(summary) | {"uncertainty"}
    typed = bc.RunResult.from_folder(cli_folder).summary
    assert typed.to_dict() == summary
    assert typed.sensors_degC == summary["sensors_degC"] and typed.exchange_steps == 1 and typed.uncertainty is None
    del summary["load_cases"]
    with pytest.raises(bc.UserInputError, match="missing key.*load_cases"):
        RunSummary.from_dict(summary)


def test_load_cases_frame_splits_bands_into_columns(cli_folder):
    summary = json.loads((cli_folder / "summary.json").read_text())
    for case in summary["load_cases"]:
        case["displacement_warm_um_band"] = [1.0, 2.0]
        case["displacement_warm_um_sigma_parts"] = {"fit": 0.1, "nut_temperature": 0.2}
    result = bc.RunResult.from_folder(cli_folder)
    result.summary = RunSummary.from_dict(summary)
    frame = result.load_cases
    assert list(frame["axial_load_N"]) == [1000.0, 6000.0]
    assert list(frame["displacement_warm_um_band_lo"]) == [1.0, 1.0]
    assert list(frame["displacement_warm_um_band_hi"]) == [2.0, 2.0]
    assert list(frame["displacement_warm_um_sigma_nut_temperature"]) == [0.2, 0.2]


def test_from_folder_names_what_is_missing(cli_folder, tmp_path):
    with pytest.raises(bc.UserInputError, match="is not a folder"):
        bc.RunResult.from_folder(tmp_path / "none")
    with pytest.raises(bc.UserInputError, match="summary.json"):
        bc.RunResult.from_folder(tmp_path)
    import shutil

    partial = shutil.copytree(cli_folder, tmp_path / "partial")
    (partial / "exchanges.csv").unlink()
    with pytest.raises(bc.UserInputError, match="has no exchanges.csv"):
        bc.RunResult.from_folder(partial)


def test_figures_are_drawn_without_pyplot(cli_folder):
    """In a fresh process (pytest may have loaded pyplot): a notebook's backend is left alone."""
    code = (f"import sys, ballscrew_cosim as bc; r = bc.RunResult.from_folder({str(cli_folder)!r}); "
            "figs = [r.plot_sensors(), r.plot_displacement(), r.plot_energy_balance(), r.plot_friction_torque()]; "
            "print([sum(len(a.lines) for a in f.axes) for f in figs], 'matplotlib.pyplot' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    # 18 sensors; the displacement cold and warm (the shipped rig's sensor reads it: no second pair of
    # lines); stored, heat in - out, the error; torque to thermal, at exchanges
    lines, pyplot = proc.stdout.split("] ")
    counts = [int(x) for x in lines.strip("[").split(",")]
    assert counts == [18, 2, 3, 2]
    assert pyplot.strip() == "False"


def test_top_level_names_resolve_and_import_loads_no_numpy():
    for name in bc.__all__:
        assert getattr(bc, name) is not None, name
    assert set(bc.__all__) == {*bc._EXPORTS, "__version__"}
    proc = subprocess.run([sys.executable, "-c", "import sys, ballscrew_cosim; print('numpy' in sys.modules)"],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.stdout.strip() == "False"   # the CLI sets the BLAS threads before NumPy loads
