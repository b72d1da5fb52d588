"""Every command that writes keeps the run's rules (CLI subprocess): a full disk gives one message
naming the output and leaves nothing partial (the previous output kept); ``--out`` a file, a run's
folder or a folder another process writes is refused before any work; ``convergence`` and a
mechanical ``calibrate`` are staged and locked like ``run``; their default folders do not nest.

References: the CLI contract (cli.py docstring; README "Outputs and exit codes": exit 2 and one line
for a user or environment mistake, never a traceback, nothing half-written) and ENOSPC from write(2)
on a tmpfs of a few pages (``mount -t tmpfs -o size=...``; root only, else the test is skipped).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
import yaml

from helpers import ROOT
from helpers.sweep import write_base, write_sweep

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

BALLSCREW = str(Path(sys.executable).parent / "ballscrew")
HANG_BOUND_S = 900  # not a timing assertion: only the bound after which a hang counts as a failure
PAGE = 4096


def ballscrew(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([BALLSCREW, *args], capture_output=True, text=True, cwd=cwd, timeout=HANG_BOUND_S)


def one_message(proc: subprocess.CompletedProcess, code: int, *words: str) -> str:
    """The CLI contract: exit ``code``, one line on stderr holding ``words``, no traceback."""
    assert "Traceback" not in proc.stderr, proc.stderr
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    lines = [line for line in proc.stderr.splitlines() if line.strip() and "|" not in line]
    assert len(lines) == 1, lines
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def mechanical_calibration(folder: Path) -> Path:
    """The shipped mechanical calibration cut to one parameter and one start (seconds, not a minute)."""
    doc = yaml.safe_load((ROOT / "scenarios" / "calibration_mechanical.yaml").read_text())
    doc["parameters"] = {"preload.force_N": doc["parameters"]["preload.force_N"]}
    doc["load_test"]["data"] = str(ROOT / "scenarios" / "calibration_data" / "twin_load_test.csv")
    doc["fit"].update(starts=1, max_evaluations=20)
    path = folder / "mechanical.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


# -- a full disk ---------------------------------------------------------------------------------------

@pytest.fixture
def small_disk(tmp_path):
    """A 2 MiB tmpfs; ``fill(keep_pages)`` leaves only that many 4 KiB pages free."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs (a real full disk) needs root")
    disk = tmp_path / "disk"
    disk.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(disk)], capture_output=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.decode().strip()}")

    def fill(keep_pages: int) -> None:
        st = os.statvfs(disk)
        free = st.f_bavail * st.f_frsize
        (disk / f"filler-{uuid.uuid4().hex[:6]}").write_bytes(b"\0" * max(0, free - keep_pages * PAGE))

    try:
        yield disk, fill
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)


def leftovers(disk: Path) -> list[str]:
    """Partial files and folders any command left (staging folders, .part, .tmp)."""
    return sorted(str(p.relative_to(disk)) for p in disk.rglob("*")
                  if ".partial-" in p.name or p.name.endswith((".part", ".tmp")) or p.name.startswith(".old-"))


def test_schema_on_a_full_disk_keeps_the_previous_file(small_disk):
    disk, fill = small_disk
    target = disk / "schema.json"
    target.write_text("previous\n")
    fill(1)  # the schema is 17 KB
    one_message(ballscrew("schema", "-o", str(target)), 2, str(target), "No space left")
    assert target.read_text() == "previous\n" and leftovers(disk) == []


@pytest.mark.parametrize("command", ["run", "convergence", "sweep", "calibrate"])
def test_a_full_disk_is_one_message_and_keeps_the_previous_output(small_disk, tmp_path, command):
    disk, fill = small_disk
    base = write_base(tmp_path)
    out = disk / "out"
    args = {
        "run": ["run", str(base), "--backend", "inprocess", "--no-progress"],
        "convergence": ["convergence", str(base), "--exchanges", "2,3,4"],
        "sweep": ["sweep", str(write_sweep(tmp_path, {"grid": {"ambient_degC": [20.0]}})), "--workers", "1",
                  "--no-progress"],
        "calibrate": ["calibrate", str(mechanical_calibration(tmp_path))],
    }[command] + ["--out", str(out)]
    first = ballscrew(*args)
    assert first.returncode == 0, first.stderr
    before = {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
    if command == "sweep":  # a new run of the same sweep must write its run folder again
        import shutil

        for run_folder in out.glob("runs/*"):
            shutil.rmtree(run_folder)
        before = {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
    fill(2)  # the lock file and the staging folder fit, the results do not
    one_message(ballscrew(*args), 2, str(out), "No space left")
    after = {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
    if command == "sweep":  # filled run by run: the inputs kept; a run's summary and the table only whole
        import pandas as pd

        from ballscrew_cosim.sweep.folder import summary_digest

        tables = ("results.csv", "results.parquet", "sweep_summary.json")
        new = {k for k in after if k not in before}
        assert {k: v for k, v in after.items() if k not in tables and k not in new} == \
            {k: v for k, v in before.items() if k not in tables}
        for name in new:  # only a run's files, each whole (leftovers() below); a summary only sealed
            assert name.startswith("runs/"), name
            if name.endswith("summary.json"):
                doc = json.loads(after[name])
                assert doc["sweep_run"]["sha256"] == summary_digest(doc)
        assert list(pd.read_csv(out / "results.csv")["run_id"]) == \
            list(pd.read_csv(out / "plan.csv")["run_id"].repeat(2))  # two load cases per run
    else:
        assert after == before  # the previous folder, byte for byte
    assert leftovers(disk) == []


def test_build_fmus_on_a_full_disk_leaves_no_part_file(small_disk):
    disk, fill = small_disk
    fill(4)  # an FMU is megabytes
    one_message(ballscrew("build-fmus", "--out", str(disk / "fmus")), 2, "No space left")
    assert leftovers(disk) == [] and not list(disk.rglob("*.fmu"))


def test_export_ssp_on_a_full_disk_keeps_the_previous_package(small_disk):
    disk, fill = small_disk
    target = disk / "quick.ssp"
    target.write_bytes(b"previous")
    fill(2)
    one_message(ballscrew("export-ssp", str(ROOT / "scenarios" / "quick.yaml"), "-o", str(target)), 2,
                str(target), "No space left")
    assert target.read_bytes() == b"previous" and leftovers(disk) == []


# -- the output folder of convergence and calibrate --------------------------------------------------

@pytest.mark.parametrize("command", ["convergence", "calibrate-mechanical", "calibrate-thermal"])
def test_out_a_file_is_refused_before_any_work(tmp_path, command):
    target = tmp_path / "file"
    target.write_text("x")
    args = {"convergence": ["convergence", str(write_base(tmp_path)), "--exchanges", "2,3,4"],
            "calibrate-mechanical": ["calibrate", str(mechanical_calibration(tmp_path))],
            "calibrate-thermal": ["calibrate", str(ROOT / "scenarios" / "calibration_bearings.yaml")]}[command]
    one_message(ballscrew(*args, "--out", str(target)), 2, "--out", str(target), "is a file")
    assert target.read_text() == "x"


@pytest.mark.parametrize("value", ["nan", "inf", "-1", "0"])
@pytest.mark.parametrize("option", ["--tolerance-um", "--tolerance-K"])
def test_convergence_tolerance_must_be_finite_and_positive(tmp_path, option, value):
    proc = ballscrew("convergence", str(write_base(tmp_path)), "--exchanges", "2,3,4", option, value,
                     "--out", str(tmp_path / "out"))
    one_message(proc, 2, option, value, "finite number > 0")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["convergence", "calibrate"])
def test_convergence_and_calibrate_refuse_a_run_folder_and_a_locked_one(tmp_path, command):
    from ballscrew_cosim.output_folder import FolderLock

    base = write_base(tmp_path)
    run = ballscrew("run", str(base), "--backend", "inprocess", "--no-progress", "--out", str(tmp_path / "run"))
    assert run.returncode == 0, run.stderr
    files = sorted(p.name for p in (tmp_path / "run").iterdir())
    args = ["convergence", str(base), "--exchanges", "2,3,4"] if command == "convergence" else \
        ["calibrate", str(mechanical_calibration(tmp_path))]
    one_message(ballscrew(*args, "--out", str(tmp_path / "run")), 2, "exchanges.csv", "which no")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == files
    with FolderLock(tmp_path / "busy"):  # as another process writing it holds it
        one_message(ballscrew(*args, "--out", str(tmp_path / "busy")), 2, "being written by another",
                    str(os.getpid()))
    assert not (tmp_path / "busy").exists()


def test_mechanical_calibration_is_written_whole_and_names_its_final_files(tmp_path):
    out = tmp_path / "cal"
    proc = ballscrew("calibrate", str(mechanical_calibration(tmp_path)), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    result = json.loads((out / "result.json").read_text())
    # the folder's own files by name (no staging folder's path, and the folder can move)
    assert result["rig_overlay"] == "rig_overlay.yaml" and result["fit_table"] == "fit_table.csv"
    assert sorted(p.name for p in out.iterdir()) == ["fit.png", "fit_table.csv", "result.json", "rig_overlay.yaml"]
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_default_convergence_folder_does_not_block_a_later_run(tmp_path):
    base = write_base(tmp_path)
    conv = ballscrew("convergence", str(base), "--exchanges", "2,3,4", cwd=tmp_path)
    assert conv.returncode == 0, conv.stderr
    run = ballscrew("run", str(base), "--backend", "inprocess", "--no-progress", cwd=tmp_path)
    assert run.returncode == 0, run.stderr  # results/<name> held convergence/ before: the run was refused
    assert (tmp_path / "results" / "sweep_base" / "summary.json").is_file()
    assert (tmp_path / "results" / "sweep_base_convergence" / "convergence.json").is_file()


# -- messages ---------------------------------------------------------------------------------------

def test_a_wrong_stage_value_is_named_as_a_value(tmp_path):
    path = mechanical_calibration(tmp_path)
    path.write_text(path.read_text().replace("stage: mechanical", "stage: Mechanical"))
    one_message(ballscrew("calibrate", str(path)), 2, "key 'stage'", "'Mechanical'", "allowed: 'mechanical'")


def test_algorithm_and_method_with_one_value_is_one_key(tmp_path):
    doc = yaml.safe_load(write_base(tmp_path).read_text())
    doc["coupling"] = {"method": "uh", "algorithm": "uh", "exchange_steps": 3}
    path = tmp_path / "both.yaml"
    path.write_text(yaml.safe_dump(doc))
    proc = ballscrew("validate", str(path))
    assert proc.returncode == 0, proc.stderr
    assert "coupling uh (3 exchange step(s))" in proc.stdout


def test_a_huge_dwell_is_refused_at_validation(tmp_path):
    doc = yaml.safe_load(write_base(tmp_path).read_text())
    doc["operating_cycle"]["dwell_s"] = 1e308
    path = tmp_path / "dwell.yaml"
    path.write_text(yaml.safe_dump(doc))
    one_message(ballscrew("validate", str(path)), 2, "operating_cycle.dwell_s", "1e+308")


def test_a_rig_overlay_symlink_loop_is_named(tmp_path):
    doc = yaml.safe_load(write_base(tmp_path).read_text())
    (tmp_path / "a.yaml").symlink_to("b.yaml")
    (tmp_path / "b.yaml").symlink_to("a.yaml")
    doc["rig_overlay"] = "a.yaml"
    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump(doc))
    one_message(ballscrew("validate", str(path)), 2, "a.yaml", "symlink loop")
