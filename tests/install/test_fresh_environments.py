"""From the outside: a wheel installed into a fresh venv runs a scenario from another folder, and
a fresh venv made from only FMPy plus an FMU's generated requirements.txt runs that FMU.

Both venvs install from the package index (pip's cache makes a second run quick); they take a
minute or two each, which is why they share one module-scoped wheel, run once per session, and one
venv serves both FMUs (grown from the mechanical FMU's list to the thermal one's, see that test).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

from helpers import ROOT
from helpers.golden import GOLDEN, VOLATILE, compare, flatten

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]


def _venv(folder: Path) -> Path:
    venv.EnvBuilder(with_pip=True, clear=True).create(folder)
    return folder / "bin" / "python"


def _pip(python: Path, *args: str) -> None:
    proc = subprocess.run([str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check", *args],
                          capture_output=True, text=True, timeout=1500)
    assert proc.returncode == 0, proc.stderr[-3000:]


def _clean_env(tmp: Path) -> dict[str, str]:
    """The user's environment without this checkout's venv (no PYTHONPATH, own cache folder)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["BALLSCREW_CACHE_DIR"] = str(tmp / "user_cache")
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if ".venv" not in p)
    return env


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                           "-w", str(out), str(ROOT)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (path,) = out.glob("ballscrew_cosim-*.whl")
    return path


def test_wheel_contains_the_package_data(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "ballscrew_rig/rigs/wzl_test_rig.yaml" in names
    assert "ballscrew_cosim/fmi/native/fmi2_loader.c" in names
    assert "ballscrew_thermal/fmi2_slave.py" in names and "ballscrew_mechanical/fmi2_slave.py" in names
    # FMI 3.0: its loader with the header it includes, and both FMI 3 front ends
    assert {"ballscrew_cosim/fmi/native/fmi3_loader.c", "ballscrew_cosim/fmi/native/python_embedding.h",
            "ballscrew_thermal/fmi3_slave.py", "ballscrew_mechanical/fmi3_slave.py",
            "ballscrew_slave/guard.py"} <= set(names)


def test_wheel_in_a_fresh_venv_runs_the_quick_scenario_from_another_folder(wheel, tmp_path):
    python = _venv(tmp_path / "venv")
    _pip(python, str(wheel))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = _clean_env(tmp_path)
    ballscrew = python.parent / "ballscrew"
    proc = subprocess.run([str(ballscrew), "run", str(ROOT / "scenarios" / "quick.yaml"), "--out", "out",
                           "--no-progress"], cwd=elsewhere, env=env, capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    assert (tmp_path / "user_cache" / "fmus" / "BallScrewThermal.fmu").is_file()  # built from package data
    summary = json.loads((elsewhere / "out" / "summary.json").read_text())
    golden = json.loads((GOLDEN / "quick_nuh.json").read_text())
    # same numbers as the checkout's golden NUH run, tolerances of tests/cosim/test_golden.py
    assert compare({k: v for k, v in summary.items() if k in golden}, golden) == []
    # the same scenario through FMI 3.0 FMUs built from the wheel's package data: the same numbers
    # (FMI 3 equals FMI 2 within 1e-12; the FMUs share one model adapter)
    proc = subprocess.run([str(ballscrew), "run", str(ROOT / "scenarios" / "quick.yaml"), "--out", "out3",
                           "--no-progress", "--fmi-version", "3"], cwd=elsewhere, env=env, capture_output=True,
                          text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (tmp_path / "user_cache" / "fmus" / "fmi3" / "BallScrewMechanical.fmu").is_file()
    summary3 = json.loads((elsewhere / "out3" / "summary.json").read_text())
    assert summary3["fmi_version"] == 3 and summary["fmi_version"] == 2
    numbers2, numbers3 = dict(_numbers(summary)), dict(_numbers(summary3))
    assert numbers3.keys() == numbers2.keys() and len(numbers2) > 40  # 46 numbers: sensors, heat flows, load cases
    for key, value in numbers2.items():
        assert numbers3[key] == pytest.approx(value, rel=1e-12, abs=1e-12), key
    bad = subprocess.run([str(ballscrew), "run", "no_such_file.yaml"], cwd=elsewhere, env=env,
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def _numbers(summary: dict):
    """(path, number) of every number of a summary.json but its VOLATILE keys."""
    for path, value in flatten({k: v for k, v in summary.items() if k not in VOLATILE}):
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            yield path, value


CHILD_RUN = """
import json, sys
from fmpy import simulate_fmu
fmu, start, outputs, stop, step = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
res = simulate_fmu(fmu, stop_time=stop, output_interval=step, step_size=step, start_values=start, output=outputs)
print(json.dumps([float(res[-1][name]) for name in outputs]))
"""
CASES = {
    "BallScrewThermal": ({"spindle_speed": 52.36, "nut_friction_torque": 0.45}, ["T1", "T17", "nut.T[1]"], 20.0, 1.0),
    "BallScrewMechanical": ({"axial_load": 3000.0, "nut.T[1]": 300.0}, ["displacement", "preload_force"], 2.0, 1.0),
}


def _run_fmu(python: Path, fmu: Path, name: str, env: dict) -> list[float]:
    start, outputs, stop, step = CASES[name]
    proc = subprocess.run([str(python), "-c", CHILD_RUN, str(fmu), json.dumps(start), json.dumps(outputs),
                           str(stop), str(step)], env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _names(requirements: str) -> set[str]:
    """The distribution names of a requirements.txt (lower case, without their version bounds)."""
    from packaging.requirements import Requirement

    lines = (line.split("#")[0].strip() for line in requirements.splitlines())
    return {Requirement(line).name.lower() for line in lines if line}


def test_fresh_venv_from_fmpy_and_each_fmus_generated_requirements_runs_it(built_fmus, tmp_path):
    """One venv for both FMUs, grown in the order that keeps each check a fresh-venv check: FMPy and
    the mechanical FMU's requirements only, run it; then the thermal FMU's requirements added, run
    that. The thermal run's venv holds more than its own list only by what the mechanical list names
    and the thermal one does not, which must be nothing but llvmlite, a requirement of numba itself
    (asserted from the venv's numba metadata), so pip installs it for the thermal list alone too."""
    requirements = {name: zipfile.ZipFile(built_fmus[name]).read("resources/requirements.txt").decode()
                    for name in CASES}
    extra = _names(requirements["BallScrewMechanical"]) - _names(requirements["BallScrewThermal"])
    assert extra <= {"llvmlite"}, extra
    python = _venv(tmp_path / "venv")
    env = _clean_env(tmp_path)
    for i, name in enumerate(("BallScrewMechanical", "BallScrewThermal")):
        listed = tmp_path / f"requirements_{name}.txt"
        listed.write_text(requirements[name], encoding="utf-8")
        _pip(python, *(["fmpy"] if i == 0 else []), "-r", str(listed))
        fresh = _run_fmu(python, built_fmus[name], name, env)
        ours = _run_fmu(Path(sys.executable), built_fmus[name], name, env)
        assert fresh == pytest.approx(ours, rel=1e-12), name  # same FMU code; only the package versions may differ
    numba_requires = subprocess.run(
        [str(python), "-c", "import importlib.metadata as m; print(*m.requires('numba'))"],
        env=env, capture_output=True, text=True, timeout=300, check=False)
    assert numba_requires.returncode == 0, numba_requires.stderr[-3000:]
    assert "llvmlite" in numba_requires.stdout.lower()
