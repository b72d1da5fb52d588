"""Native FMI hosts: a C co-simulation driver (tests/fmu/native/fmi2_driver.c) loads both FMUs
through their loader shim in a process with an empty environment, gets FMPy's numbers, fails cleanly
with a broken Python environment, and processes that load both FMUs always exit with code 0."""
from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from ballscrew_cosim.fmi.native import ENVIRONMENT_VARIABLE, libpython_path

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

DRIVER_SOURCE = Path(__file__).parent / "native" / "fmi2_driver.c"

FMPY_HOST = """
import json, sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

for run in json.loads(sys.argv[1]):
    md = read_model_description(run["dir"])
    slave = FMU2Slave(guid=md.guid, unzipDirectory=run["dir"], modelIdentifier=run["id"], instanceName=run["id"])
    slave.instantiate()
    slave.setReal([int(vr) for vr in run["inputs"]], list(run["inputs"].values()))
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    for i in range(run["steps"]):
        slave.doStep(i * run["step"], run["step"])
    values = slave.getReal(run["outputs"])
    slave.terminate()
    slave.freeInstance()
    print(json.dumps(dict(zip(map(str, run["outputs"]), values))))
"""
"""FMPy as the reference host, run like the C driver: same calls, fresh process, empty environment."""


def _inputs(name: str, variables: dict[str, int]) -> dict[str, float]:
    """Start values by variable name: a spinning, loaded drive with warm spindle and nut."""
    if name == "BallScrewThermal":
        return {"spindle_speed": 104.7, "nut_friction_torque": 0.5, "nut_position": 0.9}
    warm = {v: 298.15 for v in variables if v.startswith("spindle.T[")}
    warm.update({v: 303.15 for v in variables if v.startswith("nut.T[")})
    return {**warm, "axial_load": 1500.0, "spindle_speed": 104.7}


@pytest.fixture(scope="module")
def driver(tmp_path_factory) -> Path:
    """The C driver, compiled with the system C compiler."""
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) to build the native FMI driver")
    exe = tmp_path_factory.mktemp("native") / "fmi2_driver"
    subprocess.run([cc, "-O2", "-o", str(exe), str(DRIVER_SOURCE), "-ldl"], check=True)
    return exe


@pytest.fixture(scope="module")
def fmus(built_fmus, tmp_path_factory) -> dict[str, dict]:
    """Each FMU unpacked, with its GUID and value references by name."""
    from fmpy import read_model_description

    out = {}
    for name, path in built_fmus.items():
        folder = tmp_path_factory.mktemp(name)
        with zipfile.ZipFile(path) as zf:
            zf.extractall(folder)
        md = read_model_description(str(folder))
        reals = {v.name: v.valueReference for v in md.modelVariables if v.type == "Real"}
        outputs = [v.valueReference for v in md.modelVariables if v.type == "Real" and v.causality == "output"]
        out[name] = {"dir": str(folder), "id": name, "guid": md.guid, "reals": reals, "outputs": outputs}
    return out


def _run(fmu: dict, steps: int, step: float = 1.0) -> dict:
    """One FMU run: inputs by value reference, outputs, steps."""
    inputs = {str(fmu["reals"][k]): v for k, v in _inputs(fmu["id"], fmu["reals"]).items()}
    return {"dir": fmu["dir"], "id": fmu["id"], "guid": fmu["guid"], "inputs": inputs,
            "outputs": fmu["outputs"], "steps": steps, "step": step}


def _driver_args(driver: Path, runs: list[dict]) -> list[str]:
    """Command line of the C driver for several FMU runs in one process."""
    args = [str(driver)]
    for run in runs:
        if len(args) > 1:
            args.append("--")
        args += [run["dir"], run["id"], run["guid"], repr(run["step"]), str(run["steps"])]
        args += [f"{vr}={value!r}" for vr, value in run["inputs"].items()]
        args += ["get"] + [str(vr) for vr in run["outputs"]]
    return args


def _fmpy_args(runs: list[dict]) -> list[str]:
    return [sys.executable, "-c", FMPY_HOST, json.dumps(runs)]


def _parse_driver(stdout: str) -> list[dict[str, float]]:
    """The driver's "VR VALUE" lines, one dict per FMU ("--" ends each)."""
    results, current = [], {}
    for line in stdout.splitlines():
        if line == "--":
            results.append(current)
            current = {}
        else:
            vr, value = line.split()
            current[vr] = float(value)
    return results


@pytest.mark.parametrize("name", ["BallScrewThermal", "BallScrewMechanical"])
def test_c_host_gives_fmpys_numbers(driver, fmus, name):
    run = _run(fmus[name], steps=100)
    native = subprocess.run(_driver_args(driver, [run]), env={}, capture_output=True, text=True, check=False)
    assert native.returncode == 0, native.stderr[-3000:]
    fmpy = subprocess.run(_fmpy_args([run]), env={}, capture_output=True, text=True, check=False)
    assert fmpy.returncode == 0, fmpy.stderr[-3000:]
    (got,), want = _parse_driver(native.stdout), json.loads(fmpy.stdout)
    assert got.keys() == want.keys() and got
    # Same FMU code, same Python environment, same machine, same calls: the numbers agree to
    # rounding (in practice bit for bit); 1e-12 relative leaves room for a BLAS reduction order only.
    differ = {vr: (got[vr], want[vr]) for vr in got if not math.isclose(got[vr], want[vr], rel_tol=1e-12)}
    assert not differ, differ


def _broken_environment(tmp_path: Path, case: str) -> Path:
    """An environment file that names no usable Python (or no file at all)."""
    target = tmp_path / "python_environment.txt"
    real = Path(sys.base_prefix)
    lines = {"no file": None,
             "no libpython": ["libpython=/nonexistent/libpython3.so", f"home={real}", "executable=/x", "path=/x"],
             "no stdlib": [f"libpython={libpython_path()}", "home=/nonexistent/python", "executable=/x",
                           "path=/x"]}[case]
    if lines is not None:
        target.write_text("\n".join(lines) + "\n")
    return target


@pytest.mark.parametrize("case", ["no file", "no libpython", "no stdlib"])
def test_broken_python_environment_fails_instantiate_cleanly(driver, fmus, tmp_path, case):
    env_file = _broken_environment(tmp_path, case)
    run = _run(fmus["BallScrewMechanical"], steps=1)
    proc = subprocess.run(_driver_args(driver, [run]), env={ENVIRONMENT_VARIABLE: str(env_file)},
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 3, proc.stderr  # 3: fmi2Instantiate returned NULL, driver exited normally
    logged = proc.stderr.splitlines()[0]
    assert "status 3" in logged and ENVIRONMENT_VARIABLE in logged, logged
    expected = {"no file": str(env_file), "no libpython": "/nonexistent/libpython3.so",
                "no stdlib": "/nonexistent/python/lib/python"}[case]
    assert expected in logged, logged


def test_processes_loading_both_fmus_exit_cleanly(driver, fmus):
    """12 C-driver and 12 FMPy processes, each loading, stepping and freeing both FMUs, exit with 0.

    Regression test of pythonfmu's double release of its interpreter state at exit (heap corruption,
    abort in libgfortran's exit-time destructor); without the loader's atexit fix about 6 in 10
    C-driver runs aborted, so 12 runs all pass with the bug present with probability 0.4^12 = 2e-5.
    Two processes at a time, one step each: the runtime is the start-up (~3 s a process)."""
    runs = [_run(fmus["BallScrewThermal"], steps=1), _run(fmus["BallScrewMechanical"], steps=1)]
    commands = [_driver_args(driver, runs)] * 12 + [_fmpy_args(runs)] * 12
    def run(cmd):
        return subprocess.run(cmd, env={}, capture_output=True, text=True, check=False)

    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = list(pool.map(run, commands))
    failed = [(i, p.returncode, p.stderr[-500:]) for i, p in enumerate(procs) if p.returncode != 0]
    assert not failed, failed
