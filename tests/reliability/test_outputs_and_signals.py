"""``ballscrew run`` from outside (a subprocess, signals by os.kill): output folder, file modes,
SIGINT/SIGTERM, GIF frames, progress, and the one-message mistakes of schema / build-fmus.

The reference for every assertion is the CLI's contract (cli.py docstring, README "Outputs and exit
codes"): exit 0 / 1 / 2 / 130, one line on stderr and never a traceback, a result folder that holds
one run's complete files or nothing, and POSIX file-creation semantics for modes (mode = 0o666 or
0o777 masked by the umask, open(2) / mkdir(2)).
"""
from __future__ import annotations

import os
import re
import signal
import stat
import subprocess
import sys
import threading
import time
import tracemalloc
import uuid
from pathlib import Path

import numpy as np
import psutil
import pytest
import yaml

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

ROOT = Path(__file__).resolve().parents[2]
QUICK = ROOT / "scenarios" / "quick.yaml"
RUN_FILES = {"timeseries.csv", "exchanges.csv", "scenario.resolved.yaml", "summary.json"}
HANG_BOUND_S = 600  # not a timing assertion: only the bound after which a hang counts as a failure


BALLSCREW = str(Path(sys.executable).parent / "ballscrew")  # the installed console script


def ballscrew(*args: str, cwd: Path | None = None, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([BALLSCREW, *args], capture_output=True, text=True,
                          cwd=cwd, timeout=HANG_BOUND_S, **kwargs)


def scenario_file(tmp_path: Path, name: str = "quick", **changes) -> Path:
    """quick.yaml with top-level keys replaced (nested dicts merged one level)."""
    doc = yaml.safe_load(QUICK.read_text())
    for key, value in changes.items():
        doc[key] = {**doc[key], **value} if isinstance(value, dict) and isinstance(doc.get(key), dict) else value
    doc["name"] = name
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def message_lines(stderr: str) -> list[str]:
    """stderr without the progress bars (tqdm fragments separated by carriage returns)."""
    plain = re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", stderr)  # cursor movements of the second bar
    return [frag for frag in re.split(r"[\r\n]", plain) if frag.strip() and "|" not in frag]


def assert_one_message(proc: subprocess.CompletedProcess, code: int, *words: str) -> str:
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = message_lines(proc.stderr)
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    assert len(lines) == 1, lines
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def assert_complete_run(out: Path) -> None:
    assert {p.name for p in out.iterdir()} >= RUN_FILES
    assert not [p for p in out.parent.iterdir() if ".partial-" in p.name]


# -- output folder ---------------------------------------------------------------------------------

@pytest.mark.parametrize("entry", ["timeseries.csv", "summary.json"])
def test_output_entry_that_is_a_folder_is_refused_before_the_simulation(tmp_path, entry):
    out = tmp_path / "out"
    (out / entry).mkdir(parents=True)
    proc = ballscrew("run", str(scenario_file(tmp_path)), "--backend", "inprocess", "--out", str(out))
    assert_one_message(proc, 2, entry, str(out))
    assert "mechanical solves" not in proc.stderr  # the progress bars start with the simulation: none ran
    assert (out / entry).is_dir() and [p.name for p in out.iterdir()] == [entry]  # untouched


def test_folder_with_foreign_files_is_not_replaced(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("not a run's file")
    proc = ballscrew("run", str(QUICK), "--backend", "inprocess", "--no-progress", "--out", str(out))
    assert_one_message(proc, 2, "notes.txt")
    assert (out / "notes.txt").read_text() == "not a run's file"


def test_read_only_output_folder_is_refused_before_the_simulation(tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    args = ["run", str(QUICK), "--backend", "inprocess", "--out", str(out)]
    if os.geteuid() == 0:  # root writes a 0555 folder: make it a read-only mount in a private namespace
        proc = subprocess.run(["unshare", "-m", "sh", "-c", 'mount --bind -o ro "$0" "$0" && exec "$@"', str(out),
                               BALLSCREW, *args], capture_output=True, text=True, timeout=HANG_BOUND_S)
        if "mount" in proc.stderr or "unshare" in proc.stderr:
            pytest.skip(f"no private read-only mount here: {proc.stderr.strip()}")
    else:
        out.chmod(0o555)
        try:
            proc = ballscrew(*args)
        finally:
            out.chmod(0o755)
    assert_one_message(proc, 2, str(out), "writ")
    assert "mechanical solves" not in proc.stderr
    assert list(out.iterdir()) == []


def test_rerun_replaces_the_previous_folder_as_a_whole(tmp_path):
    out = tmp_path / "out"
    (out / "plots").mkdir(parents=True)
    for name in RUN_FILES:
        (out / name).write_text("previous run")
    (out / "plots" / "sensors.png").write_bytes(b"previous plot")
    proc = ballscrew("run", str(QUICK), "--backend", "inprocess", "--no-progress", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert_complete_run(out)
    assert not (out / "plots").exists()  # quick.yaml writes no plots: the old ones must not survive
    assert yaml.safe_load((out / "summary.json").read_text())["scenario"] == "quick"


def test_name_dot_dot_does_not_write_into_the_current_directory(tmp_path):
    doc = yaml.safe_load(QUICK.read_text())
    doc["name"] = ".."
    scenario = tmp_path / "dotdot.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    work = tmp_path / "cwd"
    work.mkdir()
    proc = ballscrew("run", str(scenario), "--backend", "inprocess", "--no-progress", cwd=work)
    assert_one_message(proc, 2, "name", "'..'")
    assert sorted(p.name for p in work.rglob("*")) in ([], ["results"])
    assert not any(p.is_file() for p in work.rglob("*"))


def _long_scenario(tmp_path: Path) -> Path:
    """quick.yaml for a day: interrupted long before its end."""
    return scenario_file(tmp_path, name="long", duration_s=86400.0)


class Run:
    """``ballscrew run`` in the background, tagged through its environment (children inherit it)."""

    def __init__(self, *args: str, progress: bool = True) -> None:
        self.tag = uuid.uuid4().hex
        env = {**os.environ, "BALLSCREW_TEST_TAG": self.tag}
        cmd = [BALLSCREW, "run", *args] + ([] if progress else ["--no-progress"])
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        self.stderr = ""
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while chunk := self.proc.stderr.read(1):
            self.stderr += chunk

    def wait_for(self, pattern: str) -> None:
        """Until stderr matches ``pattern`` (the progress bars show the phase of the run)."""
        deadline = time.monotonic() + HANG_BOUND_S
        while not re.search(pattern, self.stderr):
            assert self.proc.poll() is None, f"exited {self.proc.returncode} early: {self.stderr}"
            assert time.monotonic() < deadline, self.stderr
            time.sleep(0.05)

    def finish(self) -> int:
        code = self.proc.wait(timeout=HANG_BOUND_S)
        self._reader.join(timeout=HANG_BOUND_S)
        return code

    def tagged_processes(self) -> list[psutil.Process]:
        found = []
        for p in psutil.process_iter():
            try:
                if p.environ().get("BALLSCREW_TEST_TAG") == self.tag:
                    found.append(p)
            except (psutil.AccessDenied, psutil.NoSuchProcess, psutil.ZombieProcess):
                continue
        return found


IN_THERMAL_STEPPING = r"long \(nuh\):[^\r\n|]*\|[^|]*\|\s*[1-9]\d*/86400 s"
"""The time bar moved (it is updated every 600 s of simulated time): the thermal model steps."""


def test_second_run_into_the_same_folder_is_refused_while_the_first_runs(tmp_path):
    out = tmp_path / "out"
    first = Run(str(_long_scenario(tmp_path)), "--backend", "inprocess", "--out", str(out))
    try:
        first.wait_for(IN_THERMAL_STEPPING)
        second = ballscrew("run", str(QUICK), "--backend", "inprocess", "--no-progress", "--out", str(out))
        assert_one_message(second, 2, "another run", str(first.proc.pid))
    finally:
        first.proc.send_signal(signal.SIGINT)
        assert first.finish() == 130, first.stderr
    assert not out.exists()  # the first was interrupted, the second refused: nothing of either
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


# -- signals ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("backend, sig, attempt", [
    ("inprocess", signal.SIGINT, 0), ("inprocess", signal.SIGTERM, 0),
    ("fmu", signal.SIGINT, 0), ("fmu", signal.SIGINT, 1), ("fmu", signal.SIGINT, 2), ("fmu", signal.SIGTERM, 0),
])
def test_signal_during_run_exits_130_and_leaves_nothing(tmp_path, backend, sig, attempt):
    out = tmp_path / "out"
    run = Run(str(_long_scenario(tmp_path)), "--backend", backend, "--out", str(out))
    run.wait_for(IN_THERMAL_STEPPING)
    time.sleep(0.3 * attempt)  # land at different points of the FMU's step
    children = run.tagged_processes()
    os.kill(run.proc.pid, sig)
    code = run.finish()
    assert not out.exists()  # no partial folder (not even an empty out/)
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]
    done = subprocess.CompletedProcess([], code, "", run.stderr)
    assert "fmi2" not in run.stderr and "solver failure" not in run.stderr  # was: fmi2DoStep ... KeyboardInterrupt
    assert_one_message(done, 130, f"interrupted ({signal.Signals(sig).name})")
    assert [p for p in children if p.pid != run.proc.pid and p.is_running()] == []
    assert run.tagged_processes() == []


# -- modes -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_result_modes_follow_the_umask(tmp_path, umask):
    out = tmp_path / "out"
    scenario = scenario_file(tmp_path, outputs={"plots": False, "gif": {"enabled": True, "frame_interval_s": 150}})
    proc = ballscrew("run", str(scenario), "--backend", "inprocess", "--no-progress", "--out", str(out),
                     preexec_fn=lambda: os.umask(umask))
    assert proc.returncode == 0, proc.stderr
    assert_complete_run(out)
    for path in [out, *out.rglob("*")]:
        mode = stat.S_IMODE(path.stat().st_mode)
        expected = (0o777 if path.is_dir() else 0o666) & ~umask  # open(2) / mkdir(2) with the umask
        assert mode == expected, (path.name, oct(mode), oct(expected))


def test_unpacked_fmu_folder_mode_follows_the_umask(tmp_path, built_fmus):
    from ballscrew_cosim.fmi.backend import unpacked_dir

    fmu = tmp_path / "BallScrewMechanical.fmu"
    fmu.write_bytes(built_fmus["BallScrewMechanical"].read_bytes())
    old = os.umask(0o022)
    try:
        target = unpacked_dir(fmu)
    finally:
        os.umask(old)
    assert stat.S_IMODE(target.stat().st_mode) == 0o755  # mkdir(2): 0o777 & ~0o022; mkdtemp gave 0o700
    assert stat.S_IMODE((target / "modelDescription.xml").stat().st_mode) & 0o044 == 0o044


# -- GIF -------------------------------------------------------------------------------------------

def test_frame_store_keeps_frames_on_disk_and_back_exactly(tmp_path):
    from ballscrew_cosim.coupling.recorder import FRAME_SPOOL_DIR, FrameStore

    n_frames, nodes = 300, 20000  # 48 MB of float64 if held in memory
    token = FRAME_SPOOL_DIR.set(tmp_path)
    store = FrameStore()
    tracemalloc.start()
    for i in range(n_frames):
        store.append((float(i), 0.001 * i, {"spindle": np.full(nodes, float(i)), "nut": np.arange(3.0) + i,
                                            "counternut": np.empty(0)}))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    FRAME_SPOOL_DIR.reset(token)
    assert peak < 2_000_000  # a few frames' worth (one frame: 160 kB), not 48 MB
    store.truncate(200)  # a rolled-back interval
    frames = list(store)
    assert len(store) == len(frames) == 200
    t, z, temps = frames[123]
    assert (t, z) == (123.0, 0.123) and np.array_equal(temps["spindle"], np.full(nodes, 123.0))
    assert np.array_equal(temps["nut"], np.arange(3.0) + 123) and temps["counternut"].size == 0
    store.close()


def test_gif_has_one_frame_per_interval(tmp_path):
    from PIL import Image, ImageSequence

    out = tmp_path / "out"
    scenario = scenario_file(tmp_path, outputs={"plots": False, "gif": {"enabled": True, "frame_interval_s": 60}})
    proc = ballscrew("run", str(scenario), "--backend", "inprocess", "--no-progress", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    gif = Image.open(out / "plots" / "temperature_field.gif")
    frames = [(np.asarray(f.convert("RGB"), dtype=int), f.info["duration"]) for f in ImageSequence.Iterator(gif)]
    assert len(frames) == 300 // 60 + 1  # t = 0, 60, ..., 300 s (quick.yaml: 300 s)
    assert {duration for _, duration in frames} == {200}
    assert np.abs(frames[0][0] - frames[-1][0]).sum() > 0  # the title (t = 0 min / 5 min) and the field differ


def test_inverted_gif_range_is_refused_before_the_simulation(tmp_path):
    scenario = scenario_file(tmp_path, outputs={"gif": {"enabled": True, "temperature_range_degC": [30, 20]}})
    assert_one_message(ballscrew("validate", str(scenario)), 2, "temperature_range_degC")
    proc = ballscrew("run", str(scenario), "--backend", "inprocess", "--out", str(tmp_path / "out"))
    assert_one_message(proc, 2, "temperature_range_degC")
    assert "mechanical solves" not in proc.stderr
    assert not (tmp_path / "out").exists()


# -- progress --------------------------------------------------------------------------------------

def test_load_case_phase_shows_progress(tmp_path):
    loads = [float(f) for f in range(500, 20500, 500)]  # 40 load cases
    scenario = scenario_file(tmp_path, duration_s=60, load_cases={"axial_loads_N": loads})
    proc = ballscrew("run", str(scenario), "--backend", "inprocess", "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    expected_total = 2 * (len(loads) + 1) + 1 + 2  # cold and warm cases + friction case, 1 exchange, 2 travel
    counts = [int(n) for n in re.findall(rf"mechanical solves:[^\r\n|]*\|[^|]*\|\s*(\d+)/{expected_total}\b", proc.stderr)]
    assert counts and max(counts) > 0, proc.stderr[-2000:]


# -- other commands --------------------------------------------------------------------------------

@pytest.mark.parametrize("command", [["schema"], ["export-ssp", str(QUICK)]])
def test_file_output_into_a_missing_folder(tmp_path, command):
    proc = ballscrew(*command, "-o", str(tmp_path / "missing" / "out.file"))
    assert_one_message(proc, 2, "-o/--output", "does not exist")
    assert not (tmp_path / "missing").exists()


def test_build_fmus_out_an_existing_file(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    proc = ballscrew("build-fmus", "--out", str(target))
    assert_one_message(proc, 2, "--out", "is a file")
    assert target.read_text() == "x"


def test_second_sweep_into_the_same_folder_is_refused(tmp_path):
    from ballscrew_cosim.output_folder import FolderLock

    out = tmp_path / "sweep"
    with FolderLock(out, "sweep"):  # as a running sweep holds it
        proc = ballscrew("sweep", str(ROOT / "scenarios" / "sweep_speed_duration.yaml"), "--out", str(out),
                         "--no-progress", "--workers", "1")
    assert_one_message(proc, 2, "another sweep", str(os.getpid()))
    assert not (out / "runs").exists() or list((out / "runs").iterdir()) == []
