"""Native FMI 3.0 host: a C co-simulation driver (tests/fmu/native/fmi3_driver.c) loads both FMI 3
FMUs through their loader shim (fmi/native/fmi3_loader.c) in a process with an EMPTY environment:
FMPy's numbers, honest statuses for bad inputs and out-of-order calls, no abort for what pythonfmu3
does not implement, a wrong instantiation token -> NULL, 500 instantiate/free cycles with bounded
memory, and exit code 0 (no heap corruption), also with the FMI 2.0 FMUs in the same process.

Statuses are those FMI 3.0 prescribes (fmi3Error: the call failed, the instance stays usable unless
said otherwise; fmi3Discard: the step was not made); every non-OK status must come with a message
naming what was wrong.
"""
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
from ballscrew_cosim.fmi.native import BINARY_FOLDER, KEPT_LIBRARY
from helpers import fmu as fmu_helpers
from helpers.fmi_calls import DISCARD, ERROR, OK, Unpacked, run_script, unpack

# The FMI 2 memory bound and cycle plan (one definition, tests/fmu/test_fmu_robustness.py).
from helpers.fmu import CYCLES, MEMORY_BOUND_KIB, SOLVE_EVERY

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

NATIVE = Path(__file__).parent / "native"
NAMES = ("BallScrewThermal", "BallScrewMechanical")
THERMAL_INPUTS = {"spindle_speed": 104.7, "nut_friction_torque": 0.5, "nut_position": 0.9}
"""Start values of the thermal FMU's scalar inputs: a spinning, loaded drive."""
FMPY_HOST = """
import json, sys
from fmpy import read_model_description
from fmpy.fmi3 import FMU3Slave

for run in json.loads(sys.argv[1]):
    md = read_model_description(run["dir"])
    slave = FMU3Slave(guid=md.guid, unzipDirectory=run["dir"], modelIdentifier=run["id"], instanceName=run["id"])
    slave.instantiate()
    for vr, (value, n) in run["inputs"].items():
        slave.setFloat64([int(vr)], [value] * n)
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    for i in range(run["steps"]):
        slave.doStep(i * run["step"], run["step"])
    values = {vr: slave.getFloat64([int(vr)], nValues=n) for vr, n in run["outputs"].items()}
    slave.terminate()
    slave.freeInstance()
    print(json.dumps(values))
"""
"""FMPy as the reference host, run like the C driver: same calls, fresh process, empty environment."""


def _headers() -> Path:
    import pythonfmu3

    return Path(pythonfmu3.__file__).parent / "pythonfmu-export" / "src" / "fmi"


def _compile(out: Path, sources: list[tuple[Path, str]]) -> Path:
    """Compile and link C sources (each with extra flags) into the executable ``out``."""
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) to build the native FMI driver")
    objects = []
    for i, (source, flags) in enumerate(sources):
        obj = out.with_name(f"{out.name}.{i}.o")
        subprocess.run([cc, "-O2", "-c", f"-I{_headers()}", *flags.split(), "-o", str(obj), str(source)], check=True)
        objects.append(str(obj))
    subprocess.run([cc, "-o", str(out), *objects, "-ldl"], check=True)
    return out


@pytest.fixture(scope="module")
def driver(tmp_path_factory) -> Path:
    return _compile(tmp_path_factory.mktemp("native3") / "fmi3_driver", [(NATIVE / "fmi3_driver.c", "")])


def _with_loader(fmus: dict[str, Path]) -> dict[str, Path]:
    """The FMUs, each checked to carry the native loader (every build installs it: a failure, not a skip)."""
    for path in fmus.values():
        with zipfile.ZipFile(path) as zf:
            assert f"{BINARY_FOLDER[3]}/{KEPT_LIBRARY[3]}" in zf.namelist(), f"{path} has no native FMI 3 loader"
    return fmus


@pytest.fixture(scope="module")
def fmus3(tmp_path_factory) -> dict[str, Unpacked]:
    """Both FMI 3 FMUs (the shared build helper), unpacked."""
    built = _with_loader(fmu_helpers.fmus_of_version(3))
    return {name: unpack(built[name], tmp_path_factory.mktemp(f"{name}3")) for name in NAMES}


def _table(fmu: Unpacked) -> dict[str, tuple[int, int, str]]:
    """name -> (value reference, element count, causality), from the FMU's modelDescription.xml."""
    table = {}
    for name, var in fmu.variables.items():
        count = math.prod(int(d.start) for d in var.dimensions) if var.dimensions else 1
        table[name] = (var.valueReference, count, var.causality)
    return table


def _inputs(fmu: Unpacked) -> dict[str, tuple[float, int]]:
    """Float64 start values by VR: (value, element count); a spinning, loaded drive with warm spindle and nut."""
    table = _table(fmu)
    values = (THERMAL_INPUTS if fmu.id == "BallScrewThermal" else
              {"spindle.T": 298.15, "nut.T": 303.15, "axial_load": 1500.0, "spindle_speed": 104.7})
    return {str(table[name][0]): (value, table[name][1]) for name, value in values.items()}


def _outputs(fmu: Unpacked) -> dict[str, int]:
    """Every Float64 output: VR -> element count."""
    return {str(vr): n for name, (vr, n, causality) in _table(fmu).items()
            if causality == "output" and fmu.variables[name].type == "Float64"}


def _driver_args(driver: Path, fmu: Unpacked, steps: int, step: float = 1.0) -> list[str]:
    args = [str(driver), str(fmu.dir), fmu.id, fmu.guid, repr(step), str(steps)]
    args += [f"{vr}={value!r}*{n}" for vr, (value, n) in _inputs(fmu).items()]
    return args + ["get"] + [f"{vr}:{n}" for vr, n in _outputs(fmu).items()]


def _parse_driver(stdout: str) -> dict[str, list[float]]:
    """The driver's "VR VALUE..." lines of one FMU run."""
    return {line.split()[0]: [float(v) for v in line.split()[1:]] for line in stdout.splitlines() if line != "--"}


@pytest.mark.parametrize("name, steps", [("BallScrewThermal", 100), ("BallScrewMechanical", 3)])
def test_c_host_gives_fmpys_numbers(driver, fmus3, name, steps):
    fmu = fmus3[name]
    native = subprocess.run(_driver_args(driver, fmu, steps), env={}, capture_output=True, text=True, check=False)
    assert native.returncode == 0, native.stderr[-3000:]
    run = {"dir": str(fmu.dir), "id": fmu.id, "inputs": _inputs(fmu), "outputs": _outputs(fmu), "steps": steps,
           "step": 1.0}
    fmpy = subprocess.run([sys.executable, "-c", FMPY_HOST, json.dumps([run])], env={}, capture_output=True,
                          text=True, check=False)
    assert fmpy.returncode == 0, fmpy.stderr[-3000:]
    got, want = _parse_driver(native.stdout), json.loads(fmpy.stdout)
    assert got.keys() == want.keys() and all(len(got[vr]) == n for vr, n in _outputs(fmu).items())
    # Same FMU code, same Python environment, same calls: equal to rounding (in practice bit for bit);
    # 1e-12 relative leaves room for a BLAS reduction order only.
    differ = {vr: i for vr in got for i, (a, b) in enumerate(zip(got[vr], want[vr]))
              if not math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0) and not (math.isnan(a) and math.isnan(b))}
    assert not differ, differ
    if name == "BallScrewThermal":  # the coupling temperatures moved: the comparison is not of start values
        spindle = got[str(_table(fmu)["spindle.T"][0])]
        assert max(spindle) - min(spindle) > 1e-3


def test_processes_loading_both_fmus_exit_cleanly(driver, fmus3):
    """8 C-driver and 4 FMPy processes, each loading, stepping and freeing both FMI 3 FMUs, exit with 0.

    Regression test of pythonfmu3's double release of its interpreter state at exit (heap corruption:
    "free(): corrupted unsorted chunks", abort): without the loader's atexit fix 10 of 10 C-driver runs
    aborted. Two processes at a time, one step each: the runtime is the start-up."""
    thermal, mechanical = fmus3["BallScrewThermal"], fmus3["BallScrewMechanical"]
    c_host = _driver_args(driver, thermal, 1) + ["--"] + _driver_args(driver, mechanical, 1)[1:]
    runs = [{"dir": str(f.dir), "id": f.id, "inputs": _inputs(f), "outputs": _outputs(f), "steps": 1, "step": 1.0}
            for f in (thermal, mechanical)]
    commands = [c_host] * 8 + [[sys.executable, "-c", FMPY_HOST, json.dumps(runs)]] * 4

    def run(cmd):
        return subprocess.run(cmd, env={}, capture_output=True, text=True, check=False)

    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = list(pool.map(run, commands))
    failed = [(i, p.returncode, p.stderr[-500:]) for i, p in enumerate(procs) if p.returncode != 0]
    assert not failed, failed


def _initialised(fmu: Unpacked, start: float = 0.0) -> list[str]:
    return [f"instantiate {fmu.guid}", f"enter {start!r}", "exit"]


def _vr(fmu: Unpacked, name: str) -> tuple[int, int]:
    vr, n, _ = _table(fmu)[name]
    return vr, n


@pytest.mark.parametrize("name, variable, bad", [("BallScrewThermal", "spindle_speed", "nan"),
                                                 ("BallScrewThermal", "nut_friction_torque", "inf"),
                                                 ("BallScrewMechanical", "nut.T", "nan")])
def test_non_finite_input_is_not_ok_naming_it(driver, fmus3, name, variable, bad):
    fmu = fmus3[name]
    vr, n = _vr(fmu, variable)
    good = 104.7 if variable == "spindle_speed" else 0.5 if variable == "nut_friction_torque" else 293.15
    run = run_script(driver, fmu, _initialised(fmu) + [f"setFloat64 {vr} {n} {bad}", "step 0 1",
                                                       f"setFloat64 {vr} {n} {good!r}", "step 0 1", "free"])
    assert run.returncode == 0, run.stderr
    step, set_good, step_again = run.calls[-4:-1]
    assert step.status in (DISCARD, ERROR), step  # FMI 3.0: the step was not made
    assert any(variable in text for text in step.errors()), step.messages
    assert step.value.split()[0] == "0"  # lastSuccessfulTime: where the step started (FMI 3.0 §4.2.1)
    assert set_good.status == OK and step_again.status == OK, run.calls  # the instance survived it
    assert float(step_again.value.split()[0]) == 1.0


@pytest.mark.parametrize("h", ["0", "-1", "nan", "inf"])
def test_step_size_not_finite_and_positive_is_not_ok(driver, fmus3, h):
    fmu = fmus3["BallScrewThermal"]
    run = run_script(driver, fmu, _initialised(fmu) + [f"step 0 {h}", "step 0 1", "free"])
    assert run.returncode == 0, run.stderr
    bad, good, _ = run.calls[-3:]
    assert bad.status in (DISCARD, ERROR) and any("step size" in t for t in bad.errors()), bad
    assert good.status == OK, good


def test_out_of_order_calls_are_not_ok_and_harmless(driver, fmus3):
    fmu = fmus3["BallScrewThermal"]
    speed, _ = _vr(fmu, "spindle_speed")
    t1, n1 = _vr(fmu, "T1")
    lines = [f"instantiate {fmu.guid}", "step 0 1",           # before initialisation
             "enter 0", "step 0 1", "exit",                   # in Initialization Mode
             "step 5 1",                                      # not at the start time
             "step 0 1", "terminate", "step 1 1",             # after fmi3Terminate
             f"getFloat64 {t1} {n1}",                         # allowed after fmi3Terminate (FMI 3.0 Terminated)
             "reset", "step 0 1", f"setFloat64 {speed} 1 104.7",  # after fmi3Reset: as instantiated
             "enter 0", "exit", "step 0 1", "free"]
    run = run_script(driver, fmu, lines)
    assert run.returncode == 0, run.stderr
    # FMI 3.0: a step that cannot be made is fmi3Discard or fmi3Error (the slave's choice), never OK
    bad = {1, 3, 5, 8, 11}  # before init, in Initialization Mode, not at startTime, after terminate, after reset
    for i, call in enumerate(run.calls):
        if i in bad:
            assert call.status in (DISCARD, ERROR) and call.errors(), call  # not OK, and says why
        else:
            assert call.status == OK, call
    assert run.calls[5].status == ERROR  # the loader's own check (pythonfmu3 drops startTime)
    assert "start time" in run.calls[5].errors()[0] and "5" in run.calls[5].errors()[0]
    assert math.isfinite(float(run.calls[9].value))


@pytest.mark.parametrize("name", NAMES)
def test_wrong_or_null_instantiation_token_gives_null_naming_both(driver, fmus3, name):
    fmu = fmus3[name]
    run = run_script(driver, fmu, ["instantiate 0123-not-the-token", "instantiate NULL", f"instantiate {fmu.guid}",
                                   "free"])
    assert run.returncode == 0, run.stderr
    wrong, null, right, _ = run.calls
    assert wrong.status == ERROR and null.status == ERROR and right.status == OK  # ERROR: NULL returned
    assert "0123-not-the-token" in wrong.errors()[0] and fmu.guid in wrong.errors()[0]
    assert "NULL" in null.errors()[0] and fmu.guid in null.errors()[0]


def test_what_pythonfmu3_does_not_implement_is_an_error_not_an_abort(driver, fmus3):
    """pythonfmu3 0.3.4 throws a C++ exception through the C interface for these (std::terminate),
    or calls a slave method a co-simulation slave lacks (the instance would be lost)."""
    fmu = fmus3["BallScrewThermal"]
    t1, n1 = _vr(fmu, "T1")
    spindle, n = _vr(fmu, "spindle.T")
    run = run_script(driver, fmu, _initialised(fmu) + [f"getFloat32 {t1} {n1}", "enterEventMode",
                                                       "updateDiscreteStates", f"getFloat64 {spindle} {n - 1}",
                                                       f"getFloat64 {spindle} {n}", "free"])
    assert run.returncode == 0, run.stderr
    f32, event, update, short, full, _ = run.calls[-6:]
    assert (f32.status, event.status, update.status, short.status) == (ERROR,) * 4
    assert "Float64" in f32.errors()[0] and "eventModeUsed" in event.errors()[0]
    assert f"nValues = {n - 1}" in short.errors()[0] and f"nValues = {n}" in short.errors()[0]
    assert full.status == OK and len(full.value.split()) == n  # the instance is fine


FMPY_CATEGORIES = """
import json, sys
from fmpy import read_model_description
from fmpy.fmi3 import FMU3Slave

md = read_model_description(sys.argv[1])
log = []
slave = FMU3Slave(guid=md.guid, unzipDirectory=sys.argv[1], modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="categories")
slave.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: log.append(
    [status, category.decode(), message.decode()]))
slave.setDebugLogging(True, ["logEvents"])
slave.enterInitializationMode(startTime=0.0)
slave.exitInitializationMode()
slave.doStep(0.0, 1.0)
try:
    slave.doStep(7.0, 1.0)
except Exception:
    pass
slave.terminate()
slave.freeInstance()
print(json.dumps(log))
"""


def test_debug_categories_never_drop_an_error(fmus3):
    """pythonfmu3 filters every message, errors included, by fmi3SetDebugLogging's categories; the
    loader keeps errors: the slave's refusal of a step at the wrong time reaches the host."""
    proc = subprocess.run([sys.executable, "-c", FMPY_CATEGORIES, str(fmus3["BallScrewThermal"].dir)], env={},
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    errors = [message for status, category, message in json.loads(proc.stdout) if status == ERROR]
    assert len(errors) == 1 and "currentCommunicationPoint = 7.0" in errors[0], errors


FMPY_NULLS = """
import ctypes, json, sys
from fmpy import read_model_description
from fmpy.fmi3 import FMU3Slave

md = read_model_description(sys.argv[1])
log = []
slave = FMU3Slave(guid=md.guid, unzipDirectory=sys.argv[1], modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="nulls")
slave.instantiate(logMessage=lambda env, status, category, message: log.append(message.decode()))
slave.enterInitializationMode(startTime=0.0)
slave.exitInitializationMode()
dll, c, null = slave.dll, slave.component, None  # None: a NULL pointer
vr, string_vr = (ctypes.c_uint32 * 1)(int(sys.argv[2])), (ctypes.c_uint32 * 1)(int(sys.argv[3]))
calls = {
    "fmi3DoStep": lambda: dll.fmi3DoStep(c, ctypes.c_double(0.0), ctypes.c_double(1.0), ctypes.c_bool(True),
                                         null, null, null, null),
    "fmi3GetFMUState": lambda: dll.fmi3GetFMUState(c, null),
    "fmi3SetFMUState": lambda: dll.fmi3SetFMUState(c, null),
    "fmi3SerializedFMUStateSize": lambda: dll.fmi3SerializedFMUStateSize(c, null, null),
    "fmi3DeserializeFMUState": lambda: dll.fmi3DeserializeFMUState(c, null, ctypes.c_size_t(8), null),
    "fmi3GetFloat64": lambda: dll.fmi3GetFloat64(c, vr, ctypes.c_size_t(1), null, ctypes.c_size_t(1)),
    "fmi3SetString": lambda: dll.fmi3SetString(c, string_vr, ctypes.c_size_t(1), (ctypes.c_char_p * 1)(None),
                                               ctypes.c_size_t(1)),
    "fmi3SetDebugLogging": lambda: dll.fmi3SetDebugLogging(c, ctypes.c_bool(True), ctypes.c_size_t(2), null),
}
statuses = {}
for name, call in calls.items():
    del log[:]
    statuses[name] = [call(), list(log)]
slave.doStep(0.0, 1.0)  # still usable
slave.terminate()
slave.freeInstance()
print(json.dumps(statuses))
"""


def test_null_arguments_are_refused_not_dereferenced(fmus3):
    """pythonfmu3 0.3.4 writes through DoStep's output pointers and the FMU-state pointers, and reads
    value arrays, strings and categories, without NULL checks (a crash); the loader refuses them."""
    fmu = fmus3["BallScrewThermal"]
    string = next(name for name, var in fmu.variables.items() if var.type == "String")
    proc = subprocess.run([sys.executable, "-c", FMPY_NULLS, str(fmu.dir), str(_vr(fmu, "spindle_speed")[0]),
                           str(_vr(fmu, string)[0])], env={}, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name, (status, messages) in json.loads(proc.stdout).items():
        assert status == ERROR and len(messages) == 1 and "NULL" in messages[0] and name in messages[0], \
            (name, status, messages)


def test_state_restore_repeats_a_step_exactly(driver, fmus3):
    fmu = fmus3["BallScrewThermal"]
    spindle, n = _vr(fmu, "spindle.T")
    speed, _ = _vr(fmu, "spindle_speed")
    run = run_script(driver, fmu, _initialised(fmu) + [f"setFloat64 {speed} 1 104.7", "step 0 1", "getState",
                                                       "serialize", "step 1 1", f"getFloat64 {spindle} {n}",
                                                       "freeState", "deserialize", "setState", "step 1 1",
                                                       f"getFloat64 {spindle} {n}", "freeState", "free"])
    assert run.returncode == 0, run.stderr
    assert all(c.status == OK for c in run.calls), run.calls
    first, second = run.calls[8].value, run.calls[13].value
    assert first == second  # the same step from the same (serialised and restored) state: bit for bit


def test_failing_slave_import_gives_null_not_a_crash(driver, fmus3, tmp_path):
    """A dependency missing in the Python environment: pythonfmu3 0.3.4 would call PyObject_GetAttr
    on the NULL module (a segfault of the host); the loader imports it first and returns NULL."""
    fmu = fmus3["BallScrewThermal"]
    broken = tmp_path / fmu.id
    shutil.copytree(fmu.dir, broken)
    module = (broken / "resources" / "slavemodule.txt").read_text().strip()
    entry = broken / "resources" / f"{module}.py"
    entry.write_text("import ballscrew_missing_dependency\n" + entry.read_text())
    run = run_script(driver, Unpacked(broken, fmu.id, fmu.guid, fmu.variables), [f"instantiate {fmu.guid}"])
    assert run.returncode == 0, run.stderr
    (call,) = run.calls
    assert call.status == ERROR  # NULL
    assert "ModuleNotFoundError" in call.errors()[0] and "ballscrew_missing_dependency" in call.errors()[0]
    assert module in call.errors()[0]


@pytest.mark.parametrize("name", NAMES)
def test_500_instantiate_free_cycles_bounded_memory(driver, fmus3, name):
    """As the FMI 2 test (test_fmu_robustness): 500 cycles after a warm-up of 20, RSS growth below the
    same bound, here of a C host process."""
    fmu = fmus3[name]
    out_vr, out_n = _vr(fmu, "T1" if name == "BallScrewThermal" else "displacement")
    lines = []
    for i in range(CYCLES + 20):
        if i == 20:
            lines.append("rss")
        lines += _initialised(fmu)
        if i % SOLVE_EVERY[name] == 0:
            lines += ["step 0 1", f"getFloat64 {out_vr} {out_n}"]
        lines += ["terminate", "free"]
    lines.append("rss")
    run = run_script(driver, fmu, lines, timeout_s=600.0)
    assert run.returncode == 0, run.stderr[-2000:]
    bad = [c for c in run.calls if c.command != "rss" and c.status != OK]
    assert not bad, bad[:3]
    reads = [float(c.value) for c in run.calls if c.command == "getFloat64"]
    assert len(reads) == len(range(0, CYCLES + 20, SOLVE_EVERY[name])) and all(map(math.isfinite, reads))
    start, end = (int(c.value) for c in run.calls if c.command == "rss")
    assert end - start < MEMORY_BOUND_KIB, f"RSS grew by {end - start} KiB over {CYCLES} cycles"


COMBINED_MAIN = """
#include <string.h>
int fmi2_main(int, char **);
int fmi3_main(int, char **);
/* ORDER FMI2-ARGS... + FMI3-ARGS...: both drivers in this process, ORDER "23" or "32". */
int main(int argc, char **argv) {
    int plus = 2;
    while (plus < argc && strcmp(argv[plus], "+")) plus++;
    argv[plus] = argv[0];
    int three_first = !strcmp(argv[1], "32");
    int code = three_first ? fmi3_main(argc - plus, argv + plus) : fmi2_main(plus - 1, argv + 1);
    if (code) return code;
    return three_first ? fmi2_main(plus - 1, argv + 1) : fmi3_main(argc - plus, argv + plus);
}
"""


def test_fmi2_and_fmi3_fmus_in_one_process_exit_cleanly_with_equal_numbers(driver, fmus3, tmp_path):
    """pythonfmu 0.7's and pythonfmu3's libraries in one process (a C host and FMPy, both orders):
    their same-named C++ symbols stay local (RTLD_LOCAL), the STB_GNU_UNIQUE ones are libstdc++
    template statics. Each process exits with 0, and the FMI 2 and FMI 3 thermal FMUs in it give the
    same coupling temperatures (one adapter behind both: equal to rounding, 1e-12 relative)."""
    fmi2 = unpack(fmu_helpers.fmus_of_version(2)["BallScrewThermal"], tmp_path / "fmi2")
    main = tmp_path / "combined.c"
    main.write_text(COMBINED_MAIN)
    both = _compile(tmp_path / "both", [(NATIVE / "fmi2_driver.c", "-Dmain=fmi2_main"),
                                        (NATIVE / "fmi3_driver.c", "-Dmain=fmi3_main"), (main, "")])
    fmu3 = fmus3["BallScrewThermal"]
    spindle3, n = _vr(fmu3, "spindle.T")
    args2 = [str(fmi2.dir), fmi2.id, fmi2.guid, "1.0", "20"]
    args2 += [f"{fmi2.vr(k)}={v!r}" for k, v in THERMAL_INPUTS.items()]
    args2 += ["get"] + [str(fmi2.vr(f"spindle.T[{i}]")) for i in range(1, n + 1)]
    args3 = [str(fmu3.dir), fmu3.id, fmu3.guid, "1.0", "20"]
    args3 += [f"{_vr(fmu3, k)[0]}={v!r}" for k, v in THERMAL_INPUTS.items()] + ["get", f"{spindle3}:{n}"]
    for order in ("23", "32", "23", "32"):
        proc = subprocess.run([str(both), order, *args2, "+", *args3], env={}, capture_output=True, text=True,
                              check=False)
        assert proc.returncode == 0, (order, proc.stderr[-2000:])
        blocks = [b for b in proc.stdout.split("--\n") if b.strip()]
        fmi2_block, fmi3_block = blocks if order == "23" else blocks[::-1]
        fmi2_values = [float(line.split()[1]) for line in fmi2_block.splitlines()]
        fmi3_values = [float(v) for v in fmi3_block.split()[1:]]
        assert len(fmi2_values) == len(fmi3_values) == n
        assert all(math.isclose(a, b, rel_tol=1e-12) for a, b in zip(fmi2_values, fmi3_values))
    fmpy = subprocess.run([sys.executable, "-c", FMPY_BOTH, str(fmi2.dir), str(fmu3.dir), json.dumps(THERMAL_INPUTS)],
                          env={}, capture_output=True, text=True, check=False)
    assert fmpy.returncode == 0, fmpy.stderr[-2000:]
    assert json.loads(fmpy.stdout) <= 1e-12 * 400.0  # max |FMI 2 - FMI 3| in K (relative 1e-12 of ~300 K)


FMPY_BOTH = """
import json, sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

d2, d3, inputs = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
md2, md3 = read_model_description(d2), read_model_description(d3)
r2 = {v.name: v.valueReference for v in md2.modelVariables}
r3 = {v.name: v.valueReference for v in md3.modelVariables}
s3 = FMU3Slave(guid=md3.guid, unzipDirectory=d3, modelIdentifier="BallScrewThermal", instanceName="b")
s3.instantiate()
s3.setFloat64([r3[k] for k in inputs], list(inputs.values()))
s3.enterInitializationMode(startTime=0.0)
s3.exitInitializationMode()
s2 = FMU2Slave(guid=md2.guid, unzipDirectory=d2, modelIdentifier="BallScrewThermal", instanceName="a")
s2.instantiate()
s2.setReal([r2[k] for k in inputs], list(inputs.values()))
s2.setupExperiment(startTime=0.0)
s2.enterInitializationMode()
s2.exitInitializationMode()
for i in range(20):
    s2.doStep(i * 1.0, 1.0)
    s3.doStep(i * 1.0, 1.0)
n = len([k for k in r2 if k.startswith("spindle.T[")])
a = s2.getReal([r2[f"spindle.T[{i}]"] for i in range(1, n + 1)])
b = s3.getFloat64([r3["spindle.T"]], nValues=n)
for s in (s2, s3):
    s.terminate()
    s.freeInstance()
print(json.dumps(max(abs(x - y) for x, y in zip(a, b))))
"""
"""Both versions of the thermal FMU interleaved in one FMPy process."""
