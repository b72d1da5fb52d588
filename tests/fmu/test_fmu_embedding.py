"""What an FMU embeds and how it fails: generated requirements, one set of module names per code,
honest FMI status for a bad environment, bad parameters and fixed parameters set too late."""
from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
import textwrap
import zipfile
from importlib import metadata
from pathlib import Path

import pytest
from helpers import ROOT

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

FMI2_ERROR = 3
"""fmi2Status value of fmi2Error (FMI 2.0.4 standard, section 2.1.3)."""


def _third_party_imports(folder: Path) -> set[str]:
    """Top-level names of absolute imports in every .py file under ``folder`` that are not stdlib
    and not modules or packages shipped inside ``folder`` itself (an independent scan of the FMU,
    not the builder's reachability walk)."""
    local = {p.stem for p in folder.glob("*.py")} | {p.name for p in folder.iterdir() if p.is_dir()}
    names = set()
    for path in folder.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n not in local}


def _distribution_names(requirements_txt: str) -> set[str]:
    out = set()
    for line in requirements_txt.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            out.add(re.sub(r"[-_.]+", "-", re.split(r"[<>=!~\[ ;]", line, maxsplit=1)[0]).lower())
    return out


def test_requirements_cover_every_import_of_the_embedded_code(built_fmus, tmp_path):
    distributions = metadata.packages_distributions()
    for name, fmu in built_fmus.items():
        folder = tmp_path / name
        zipfile.ZipFile(fmu).extractall(folder)
        listed = _distribution_names((folder / "resources" / "requirements.txt").read_text())
        imports = _third_party_imports(folder / "resources")
        assert "numpy" in imports and "pydantic" in imports, name  # the scan sees the model code
        for module in sorted(imports):
            dists = {re.sub(r"[-_.]+", "-", d).lower() for d in distributions.get(module, [])}
            assert dists & listed, f"{name}: import '{module}' ({dists or 'no distribution'}) not in requirements.txt"
    thermal = _distribution_names(zipfile.ZipFile(built_fmus["BallScrewThermal"]).read(
        "resources/requirements.txt").decode())
    assert {"numba", "pandas"} <= thermal  # a hand-written list once missed both


def _extract(fmu: Path, folder: Path) -> Path:
    zipfile.ZipFile(fmu).extractall(folder)
    return folder


def _run_in_child(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a new interpreter started in tests/ (so ``helpers`` is importable, as ``-c``
    puts the working folder first on the path)."""
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300, check=False,
                          cwd=ROOT / "tests")


CHILD_HELPERS = """
from helpers.fmu import fmu_slave, instantiate
from fmpy.fmi1 import FMICallException
"""


@pytest.mark.parametrize("name, parameter, value, expected", [
    ("BallScrewThermal", "alpha_sink", -1.0, "parameter alpha_sink = -1.0; allowed: a finite number > 0"),
    ("BallScrewThermal", "time_increment", 0.0, "parameter time_increment = 0.0; allowed: a finite number > 0"),
    ("BallScrewMechanical", "mapping", "nonsense", "parameter mapping = 'nonsense'; allowed: interpolation"),
])
def test_bad_parameter_fails_exit_initialization_with_its_message(built_fmus, tmp_path, name, parameter, value,
                                                                   expected):
    folder = _extract(built_fmus[name], tmp_path / name)
    setter = {bool: "setBoolean", float: "setReal", str: "setString"}[type(value)]
    proc = _run_in_child(CHILD_HELPERS + f"""
log = []
slave, refs, logger = fmu_slave({str(folder)!r}, {name!r}, log)
instantiate(slave, logger)
assert slave.component
slave.setupExperiment(startTime=0.0)
slave.{setter}([refs[{parameter!r}]], [{value!r}])
slave.enterInitializationMode()
try:
    slave.exitInitializationMode()
    print("STATUS 0")
except FMICallException as exc:
    print("STATUS", exc.status)
print("LOG", *[m for s, m in log if s >= 3], sep=chr(10))
slave.freeInstance()
""")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"STATUS {FMI2_ERROR}" in proc.stdout, proc.stdout  # the failing call reports fmi2Error
    assert expected in proc.stdout, proc.stdout  # one message naming parameter, value and what is allowed


def test_fixed_parameter_set_after_initialisation_is_refused(built_fmus, tmp_path):
    folder = _extract(built_fmus["BallScrewThermal"], tmp_path / "thermal")
    proc = _run_in_child(CHILD_HELPERS + f"""
log = []
slave, refs, logger = fmu_slave({str(folder)!r}, "BallScrewThermal", log)
instantiate(slave, logger)
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
try:
    slave.setReal([refs["alpha_sink"]], [50.0])
    print("STATUS 0")
except FMICallException as exc:
    print("STATUS", exc.status)
print("LOG", *[m for s, m in log if s >= 3], sep=chr(10))
slave.terminate()
slave.freeInstance()
""")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"STATUS {FMI2_ERROR}" in proc.stdout, proc.stdout
    assert "alpha_sink has fixed variability" in proc.stdout, proc.stdout


def test_missing_package_fails_instantiate_naming_it_and_the_pip_command(built_fmus, tmp_path):
    folder = _extract(built_fmus["BallScrewMechanical"], tmp_path / "mech")
    resources = folder / "resources"
    entry = (resources / "slavemodule.txt").read_text().strip()
    req_file = resources / (entry.rpartition("_fmi")[0] + "_src") / "requirements.json"  # build.vendor_package
    reqs = json.loads(req_file.read_text())
    reqs["not_a_real_package_xyz"] = "not-a-real-package-xyz>=1.0"
    req_file.write_text(json.dumps(reqs))
    proc = _run_in_child(CHILD_HELPERS + f"""
log = []
slave, refs, logger = fmu_slave({str(folder)!r}, "BallScrewMechanical", log)
instantiate(slave, logger)
print("COMPONENT", bool(slave.component))
print("LOG", *[m for s, m in log], sep=chr(10))
""")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "COMPONENT False" in proc.stdout  # fmi2Instantiate returns NULL
    assert "lacks not-a-real-package-xyz>=1.0" in proc.stdout, proc.stdout
    assert "python -m pip install 'not-a-real-package-xyz>=1.0'" in proc.stdout, proc.stdout


def _preload_forces(folders: dict[str, Path]) -> dict[str, float]:
    """preload_force of the mechanical FMU in each unpacked folder, all loaded in one FMPy child
    process in this order (no load: the preload state)."""
    proc = _run_in_child(CHILD_HELPERS + f"""
values = {{}}
for key, folder in {[(k, str(v)) for k, v in folders.items()]!r}:
    log = []
    slave, refs, logger = fmu_slave(folder, "BallScrewMechanical", log, instance=key)
    instantiate(slave, logger)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 1.0)
    values[key] = slave.getReal([refs["preload_force"]])[0]
    slave.terminate()
    slave.freeInstance()
print("VALUES", values)
""")
    assert proc.returncode == 0, proc.stderr[-2000:]
    return ast.literal_eval(proc.stdout.split("VALUES", 1)[1].strip())


def _entry(folder: Path) -> str:
    return (folder / "resources" / "slavemodule.txt").read_text().strip()


def test_builds_of_the_same_code_share_their_module_names_and_each_uses_its_own_rig(tmp_path, rig_path):
    """Another rig (a preload of 3000 N instead of the rig's) changes the FMU, not its code: both
    builds vendor the code under one name (so its compiled kernels are cached once for both), and
    in one process each still reads its own rig (the preload state's force is the rig's preload)."""
    from ballscrew_cosim.fmi.build import build_fmus
    from ballscrew_rig import load_rig

    preload = float(load_rig(rig_path).preload.force_N)
    variant = tmp_path / "rig_variant.yaml"
    text = rig_path.read_text()
    assert text.count(f"force_N: {{value: {preload!r}") == 1
    variant.write_text(text.replace(f"force_N: {{value: {preload!r}", "force_N: {value: 3000.0"))
    dirs = {"a": _extract(build_fmus(tmp_path / "a")["BallScrewMechanical"], tmp_path / "x_a"),
            "b": _extract(build_fmus(tmp_path / "b", rig_path=variant)["BallScrewMechanical"], tmp_path / "x_b")}
    assert _entry(dirs["a"]) == _entry(dirs["b"])
    forces = _preload_forces(dirs)
    assert forces["a"] == pytest.approx(preload, rel=1e-6) and forces["b"] == pytest.approx(3000.0, rel=1e-6)


def test_two_builds_of_other_code_in_one_process_run_their_own_code(tmp_path):
    """Build B is built from a copy of the mechanical package whose adapter adds 1000 N to
    preload_force (first on the build's path); both in one FMPy process: B must show the patch, A
    must not, and their module names differ."""
    import shutil

    from ballscrew_cosim.fmi.build import build_fmus

    a = build_fmus(tmp_path / "a")["BallScrewMechanical"]
    patched = tmp_path / "patched_src"
    shutil.copytree(ROOT / "mechanical_fmu_src" / "ballscrew_mechanical", patched / "ballscrew_mechanical",
                    ignore=shutil.ignore_patterns("__pycache__"))
    adapter = patched / "ballscrew_mechanical" / "fmu_adapter.py"
    text = adapter.read_text()
    assert "return float(self._result[name])" in text
    adapter.write_text(text.replace("return float(self._result[name])", "return float(self._result[name]) + 1000.0"))
    build_b = ("import sys; from pathlib import Path; "
               "from ballscrew_cosim.fmi.build import build_fmus; build_fmus(Path(sys.argv[1]))")
    proc = subprocess.run([sys.executable, "-c", build_b, str(tmp_path / "b")], capture_output=True, text=True, timeout=600, check=False,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(
                              [str(patched), *filter(None, [os.environ.get("PYTHONPATH")])])})
    assert proc.returncode == 0, proc.stderr[-3000:]
    dirs = {"a": _extract(a, tmp_path / "x_a"),
            "b": _extract(tmp_path / "b" / "BallScrewMechanical.fmu", tmp_path / "x_b")}
    assert _entry(dirs["a"]) != _entry(dirs["b"])
    forces = _preload_forces(dirs)
    assert forces["b"] - forces["a"] == pytest.approx(1000.0, abs=1e-6)  # the patched build ran its own code


def test_bytes_that_are_no_state_give_fmi2error_and_the_instance_stays_usable(built_fmus, tmp_path):
    """FMPy as the host: fmi2DeSerializeFMUstate of bytes that are no state of this FMU used to make
    the slave raise, which pythonfmu turns into fmi2Fatal after releasing the slave object (the loader
    then refused every later call: "cannot be used any more"). The slave now refuses them: fmi2Error
    with a message, and the instance reads and steps on (FMI 2.0 allows calls after fmi2Error)."""
    folder = _extract(built_fmus["BallScrewMechanical"], tmp_path / "mech")
    proc = _run_in_child(CHILD_HELPERS + f"""
log = []
slave, refs, logger = fmu_slave({str(folder)!r}, "BallScrewMechanical", log)
instantiate(slave, logger)
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
try:
    slave.deSerializeFMUstate(b"not a state of this FMU")
    print("DESERIALIZE 0")
except FMICallException as exc:
    print("DESERIALIZE", exc.status)
for attempt in range(3):
    try:
        slave.getReal([refs["displacement"]])
        print("STATUS 0")
    except FMICallException as exc:
        print("STATUS", exc.status)
try:
    slave.doStep(0.0, 1.0)
except FMICallException as exc:
    print("STEP", exc.status)
slave.freeInstance()
print("LOG", *[m for s, m in log if s >= 3], sep=chr(10))
print("EXIT")
""")
    assert proc.returncode == 0, proc.stderr[-2000:]  # the host survives and exits normally
    assert f"DESERIALIZE {FMI2_ERROR}" in proc.stdout, proc.stdout
    assert proc.stdout.count("STATUS 0") == 3 and "STEP" not in proc.stdout, proc.stdout  # usable
    assert "fmi2DeSerializeFMUstate of 23 bytes refused" in proc.stdout and "EXIT" in proc.stdout


def test_second_instance_from_a_new_unpack_after_the_first_folder_was_deleted(built_fmus, tmp_path):
    """libcosim unpacks an FMU anew for every run and deletes the old folder; the build's modules stay
    imported in the process, so the second instance must not need files of the first copy."""
    first = _extract(built_fmus["BallScrewThermal"], tmp_path / "first")
    second = tmp_path / "second"
    proc = _run_in_child(CHILD_HELPERS + f"""
import shutil, zipfile
for folder in ({str(first)!r}, {str(second)!r}):
    if folder == {str(second)!r}:
        shutil.rmtree({str(first)!r})
        zipfile.ZipFile({str(built_fmus["BallScrewThermal"])!r}).extractall(folder)
    log = []
    slave, refs, logger = fmu_slave(folder, "BallScrewThermal", log)
    instantiate(slave, logger)
    print("COMPONENT", bool(slave.component))
    print(*[m for s, m in log], sep=chr(10))
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.setReal([refs["spindle_speed"], refs["nut_friction_torque"]], [104.7, 0.5])
    slave.doStep(0.0, 1.0)
    print("T1", slave.getReal([refs["T1"]])[0])
    slave.terminate()
    slave.freeInstance()
""")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.count("COMPONENT True") == 2, proc.stdout
    t1 = [float(line.split()[1]) for line in proc.stdout.splitlines() if line.startswith("T1")]
    assert len(t1) == 2 and t1[0] == t1[1] > 293.15  # same FMU and inputs: the same first step, bit for bit
