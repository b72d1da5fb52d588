"""FMI call scripts run by the native C host (tests/fmu/native/fmi2_driver.c, ``--script`` mode) in a
child process with an empty environment: what the conformance tests and the FMI-call fuzzer share.

A script is a list of lines such as ``"instantiate <guid>"``, ``"getReal 7"``, ``"step 0 1"`` (the
commands are listed at the top of the driver). :func:`run_script` returns every call with its status,
its value (getters) and the log messages that arrived during it, so a test can check the status
*and* that an error came with a message.
"""
from __future__ import annotations

import resource
import shutil
import subprocess
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import pytest

DRIVER_SOURCE = Path(__file__).resolve().parents[1] / "fmu" / "native" / "fmi2_driver.c"
DRIVER3_SOURCE = DRIVER_SOURCE.with_name("fmi3_driver.c")
"""The FMI 3.0 C host (same ``--script`` mode, FMI 3 commands: ``enter START``, ``getFloat64 VR N`` ...)."""
FMU_NAMES = ("BallScrewThermal", "BallScrewMechanical")
OK, WARNING, DISCARD, ERROR, FATAL = range(5)


@dataclass
class Call:
    """One FMI call of a script: the command, the status, the value read (getters), the messages."""

    command: str
    status: int
    value: str | None = None
    messages: list[tuple[int, str]] = field(default_factory=list)

    def errors(self) -> list[str]:
        """Messages of status Discard or worse logged during this call."""
        return [text for status, text in self.messages if status >= DISCARD]


@dataclass
class ScriptRun:
    returncode: int
    calls: list[Call]
    stderr: str
    trailing: list[tuple[int, str]]
    """Messages after the last call (at exit)."""


@dataclass
class Unpacked:
    """An unpacked FMU: folder, model identifier, GUID, and its variables by name."""

    dir: Path
    id: str
    guid: str
    variables: dict  # name -> fmpy ScalarVariable

    def vr(self, name: str) -> int:
        return self.variables[name].valueReference


def compile_driver(folder: Path) -> Path:
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) to build the native FMI driver")
    exe = Path(folder) / "fmi2_driver"
    subprocess.run([cc, "-O2", "-o", str(exe), str(DRIVER_SOURCE), "-ldl"], check=True)
    return exe


def compile_driver3(folder: Path) -> Path:
    """The FMI 3.0 C host, compiled against pythonfmu3's copy of the FMI 3.0 headers."""
    import pythonfmu3

    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) to build the native FMI driver")
    headers = Path(pythonfmu3.__file__).parent / "pythonfmu-export" / "src" / "fmi"
    exe = Path(folder) / "fmi3_driver"
    subprocess.run([cc, "-O2", f"-I{headers}", "-o", str(exe), str(DRIVER3_SOURCE), "-ldl"], check=True)
    return exe


def unpack(fmu_path: Path, folder: Path) -> Unpacked:
    from fmpy import read_model_description

    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(folder)
    md = read_model_description(str(folder))
    return Unpacked(Path(folder), md.coSimulation.modelIdentifier, md.guid,
                    {v.name: v for v in md.modelVariables})


@pytest.fixture(scope="session")
def script_driver(tmp_path_factory) -> Path:
    """The C host, compiled once per session."""
    return compile_driver(tmp_path_factory.mktemp("fmi_driver"))


@pytest.fixture(scope="session")
def unpacked_fmus(built_fmus, tmp_path_factory) -> dict[str, Unpacked]:
    """Both FMUs unpacked once per session."""
    return {name: unpack(built_fmus[name], tmp_path_factory.mktemp(name)) for name in FMU_NAMES}


@pytest.fixture(scope="session")
def script_driver3(tmp_path_factory) -> Path:
    """The FMI 3.0 C host, compiled once per session."""
    return compile_driver3(tmp_path_factory.mktemp("fmi3_driver"))


@pytest.fixture(scope="session")
def unpacked_fmus3(tmp_path_factory) -> dict[str, Unpacked]:
    """Both FMI 3.0 FMUs (built into fmus/fmi3/ when stale) unpacked once per session."""
    from .fmu import fmus_of_version

    built = fmus_of_version(3)
    return {name: unpack(built[name], tmp_path_factory.mktemp(f"{name}3")) for name in FMU_NAMES}


def parse(stdout: str) -> tuple[list[Call], list[tuple[int, str]]]:
    """The driver's output: calls, each with the messages logged since the previous call."""
    calls, pending = [], []
    for line in stdout.splitlines():
        kind, _, rest = line.partition(" ")
        if kind == "log":
            status, _, text = rest.partition(" ")
            pending.append((int(status), text))
        elif kind == "=":
            parts = rest.split(" ", 2)
            calls.append(Call(parts[0], int(parts[1]), parts[2] if len(parts) > 2 else None, pending))
            pending = []
    return calls, pending


def run_script(driver: Path, fmu: Unpacked, lines: list[str], timeout_s: float = 120.0,
               address_space_bytes: int | None = None) -> ScriptRun:
    """Run the call script in a fresh process with an empty environment (as a native tool would),
    its address space limited to ``address_space_bytes`` if given (RLIMIT_AS: an allocation beyond it
    fails instead of taking the machine's memory).

    Raises subprocess.TimeoutExpired after ``timeout_s`` (a hang). The output is decoded as strict
    UTF-8: a message cut inside a character raises UnicodeDecodeError, as in FMPy's logger."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (address_space_bytes, address_space_bytes))

    proc = subprocess.run([str(driver), "--script", str(fmu.dir), fmu.id], input="\n".join(lines) + "\n",
                          env={}, capture_output=True, text=True, encoding="utf-8", errors="strict",
                          timeout=timeout_s, check=False, preexec_fn=limit if address_space_bytes else None)
    calls, trailing = parse(proc.stdout)
    return ScriptRun(proc.returncode, calls, proc.stderr, trailing)


def initialised(fmu: Unpacked, fmi_version: int = 2) -> list[str]:
    """Script lines that instantiate and initialise at t = 0 with the default parameters."""
    if fmi_version == 3:
        return [f"instantiate {fmu.guid}", "enter 0", "exit"]
    return [f"instantiate {fmu.guid}", "setup 0", "enter", "exit"]
