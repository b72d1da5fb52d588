"""Both FMUs, FMI 2.0 and 3.0, in the native C hosts of the test suite (tests/fmu/native/, script
mode, a fresh process with an empty environment): what a careless or hostile host does after the
normal calls. Calls on a freed instance (and a second free), a refused deserialisation followed by
the restore of a state saved before, a non-finite friction curve in external-input mode, one step of
1e9 increments, and messages cut inside a UTF-8 character.

Statuses (FMI 2.0 §2.1.3, FMI 3.0 §2.2.3): fmiError for a call that failed (the instance stays
usable where FMI says so), fmiDiscard for a step that was not made; every one with a message.
"""
from __future__ import annotations

import subprocess
import sys

import pytest
from ballscrew_thermal.fmu_adapter import MAX_INCREMENTS_PER_STEP
from helpers.fmi_calls import (
    DISCARD,
    ERROR,
    FMU_NAMES,
    OK,
    Unpacked,
    initialised,
    run_script,
    script_driver,
    script_driver3,
    unpacked_fmus,
    unpacked_fmus3,
)

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

__all__ = ["script_driver", "script_driver3", "unpacked_fmus", "unpacked_fmus3"]  # fixtures used here

VERSIONS = (2, 3)
ADDRESS_SPACE_BYTES = 3 * 1024**3
"""RLIMIT_AS of the step-size test's host (3 GiB): a normal thermal run takes well under it (checked
with a step of 1e6 increments); the unbounded step of 1e9 increments needed 7.9 GB (issue report)."""


@pytest.fixture
def host(request, script_driver, script_driver3, unpacked_fmus, unpacked_fmus3):
    """(C host, unpacked FMUs, FMI version) for the test's ``version`` parameter."""
    version = request.node.callspec.params["version"]
    return (script_driver, unpacked_fmus, 2) if version == 2 else (script_driver3, unpacked_fmus3, 3)


def _step(version: int, t: str, h: str) -> str:
    return f"step {t} {h}"


def _set_real(fmu: Unpacked, version: int, name: str, value: str) -> str:
    """Set a Float64 / Real input; FMI 3: the whole array ``name``, FMI 2: its element ``name[3]``."""
    if version == 3:
        var = fmu.variables[name]
        count = int(var.dimensions[0].start) if var.dimensions else 1
        return f"setFloat64 {var.valueReference} {count} {value}"
    scalar = fmu.variables.get(name) or fmu.variables[f"{name}[3]"]
    return f"setReal {scalar.valueReference} {value}"


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", FMU_NAMES)
def test_calls_on_a_freed_instance_and_a_second_free_are_refused(host, version, name):
    """Before: SIGSEGV or "double free or corruption" (abort). Now: fmiError, a message on stderr
    naming the call, nothing touched; a new instance of the same process works."""
    driver, fmus, _ = host
    fmu = fmus[name]
    lines = initialised(fmu, version) + [_step(version, "0", "1"), "freeKeep", _step(version, "1", "1"),
                                         "terminate", "freeKeep"]
    lines += initialised(fmu, version) + [_step(version, "0", "1"), "free"]
    run = run_script(driver, fmu, lines)
    assert run.returncode == 0, f"exit {run.returncode} (negative: killed by that signal); {run.stderr[-2000:]}"
    after_free = run.calls[len(initialised(fmu, version)) + 2:][:2]
    assert [c.status for c in after_free] == [ERROR, ERROR]
    prefix = f"fmi{version}"
    assert f"{prefix}DoStep refused: the instance" in run.stderr and "not a live instance" in run.stderr
    assert f"{prefix}Terminate refused" in run.stderr and f"{prefix}FreeInstance refused" in run.stderr
    assert run.calls[-2].status == OK  # the next instance steps


@pytest.mark.parametrize("version", VERSIONS)
def test_a_refused_deserialisation_leaves_the_instance_usable(host, version):
    """Before: the garbage made the slave raise, the instance was lost and every later call refused
    ("cannot be used any more"), even restoring the state saved before, which FMI allows after an
    fmiError. Now: fmiError with a message, the host's state slot unchanged, and that state restores
    (the FMU's time with it: the step from t = 1 is accepted, FMI: the time of the state)."""
    driver, fmus, _ = host
    fmu = fmus["BallScrewThermal"]
    lines = initialised(fmu, version) + [_step(version, "0", "1"), "getState", "serialize", _step(version, "1", "1"),
                                         "deserializeText garbage", "setState", _step(version, "1", "1"),
                                         "deserialize", "setState", _step(version, "1", "1"), "free"]
    run = run_script(driver, fmu, lines)
    assert run.returncode == 0, run.stderr[-2000:]
    calls = dict(zip(range(len(lines)), run.calls))
    first = len(initialised(fmu, version))
    garbage, restore, step = calls[first + 4], calls[first + 5], calls[first + 6]
    assert garbage.status == ERROR and "refused" in garbage.errors()[0] and "not a serialised state" in garbage.errors()[0]
    assert (restore.status, step.status) == (OK, OK), (restore, step)
    assert [calls[first + k].status for k in (7, 8, 9)] == [OK, OK, OK]  # real bytes still deserialise


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("bad", ["nan", "inf"])
def test_non_finite_friction_curve_in_external_input_mode_is_discarded(host, version, bad):
    """docs/fmu.md: a non-finite input makes the step return Discard naming it. Before: the curve,
    unused in external-input mode (internal_cycle = false, the default), was accepted with fmiOK."""
    driver, fmus, _ = host
    fmu = fmus["BallScrewThermal"]
    lines = initialised(fmu, version) + [_set_real(fmu, version, "nut_friction_curve.torque", bad),
                                         _step(version, "0", "1"),
                                         _set_real(fmu, version, "nut_friction_curve.torque", "0.5"),
                                         _step(version, "0", "1"), "free"]
    run = run_script(driver, fmu, lines)
    assert run.returncode == 0, run.stderr[-2000:]
    first = len(initialised(fmu, version))
    step, again = run.calls[first + 1], run.calls[first + 3]
    element = "1" if version == 3 else "3"  # FMI 3 sets every element, FMI 2 element 3
    assert step.status == DISCARD and f"nut_friction_curve.torque[{element}] = {bad}" in step.errors()[0]
    assert again.status == OK  # the instance steps on


@pytest.mark.parametrize("version", VERSIONS)
def test_a_step_of_more_increments_than_the_limit_is_discarded_before_allocating(host, version):
    """One step of 1e9 s at the 1 s increment: Discard at once with a message naming the limit, in a
    host limited to 3 GiB of address space (before: it grew to 7.9 GB, here a MemoryError message
    that did not name any limit). The largest allowed step runs in that host."""
    driver, fmus, _ = host
    fmu = fmus["BallScrewThermal"]
    lines = initialised(fmu, version) + [_step(version, "0", "1e9"), _step(version, "0", "1"), "free"]
    run = run_script(driver, fmu, lines, address_space_bytes=ADDRESS_SPACE_BYTES)
    assert run.returncode == 0, run.stderr[-2000:]
    first = len(initialised(fmu, version))
    huge, normal = run.calls[first], run.calls[first + 1]
    assert huge.status == DISCARD, huge
    assert f"at most {MAX_INCREMENTS_PER_STEP} increments per step" in huge.errors()[0]
    assert normal.status == OK


@pytest.mark.parametrize("version", VERSIONS)
def test_a_cut_identifier_in_a_message_ends_at_a_character_boundary(host, version):
    """The loader quotes at most 256 bytes of a wrong GUID / instantiation token; 'x' + 200 'é' put
    byte 256 inside a character (run_script decodes strictly: before, UnicodeDecodeError)."""
    driver, fmus, _ = host
    fmu = fmus["BallScrewThermal"]
    run = run_script(driver, fmu, ["instantiate x" + "é" * 200])
    assert run.returncode == 0 and run.calls[0].status == ERROR
    assert "x" + "é" * 127 + '"' in run.calls[0].errors()[0]  # 1 + 2 * 127 = 255 bytes, the last whole one


FMPY_LONG_STRING = """
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

md = read_model_description(sys.argv[1])
rig = next(v.valueReference for v in md.modelVariables if v.name == "rig")
slave = FMU2Slave(guid=md.guid, unzipDirectory=sys.argv[1], modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="long")
slave.instantiate()  # FMPy's default logger: its C proxy formats into 2048 bytes, then decodes UTF-8
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.setString([rig], [sys.argv[2] + "\\u00e9" * 1500])  # 3000 bytes or more: the message quotes the path
try:
    slave.exitInitializationMode()
except Exception as exc:
    print("refused:", type(exc).__name__)
"""


@pytest.mark.parametrize("lead", ["", "x"])  # one of the two puts FMPy's byte 2047 inside a character
def test_a_long_message_reaches_fmpys_logger_cut_at_a_character_boundary(unpacked_fmus, lead):
    """A refused long String parameter: the message quotes the 3000-byte value. FMPy's FMI 2 logger
    proxy cut it at byte 2047, inside a character, and its logger raised UnicodeDecodeError in the
    callback (the message was lost). Now the loader cuts it below that, at a character boundary."""
    fmu = unpacked_fmus["BallScrewThermal"]
    proc = subprocess.run([sys.executable, "-c", FMPY_LONG_STRING, str(fmu.dir), lead], capture_output=True,
                          text=True, encoding="utf-8", timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "UnicodeDecodeError" not in proc.stderr and "Exception ignored" not in proc.stderr, proc.stderr[-2000:]
    errors = [line for line in proc.stdout.splitlines() if line.startswith("[ERROR]")]
    assert errors and "initialisation failed" in errors[0] and errors[0].endswith("[message cut]"), proc.stdout[-500:]
    assert "refused: FMICallException" in proc.stdout
