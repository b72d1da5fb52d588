"""Ctrl-C in a notebook: a process running the API gets SIGINT in the middle of a run; the API raises
KeyboardInterrupt (between model calls: no solver failure from an FMU interrupted inside a call) and
leaves no output folder and no staging folder."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time

import pytest
from helpers import ROOT

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

HANG_BOUND_S = 600   # not a timing assertion: the bound after which a hang counts as a failure
SCRIPT = """
import sys
import ballscrew_cosim as bc

scenario = bc.load_scenario({quick!r}).with_changes(name="long", duration_s=86400)
try:
    bc.simulate(scenario, backend={backend!r}, out={out!r}, progress=True)
except KeyboardInterrupt:
    print("KeyboardInterrupt raised", flush=True)
    sys.exit(42)
except Exception as exc:
    print(f"other exception: {{type(exc).__name__}}: {{exc}}", flush=True)
    sys.exit(1)
print("finished", flush=True)
"""
STEPPING = r"long \(nuh\):[^\r\n|]*\|[^|]*\|\s*[1-9]\d*/86400 s"
"""The time bar moved (it is updated every 600 s of simulated time): the thermal model steps."""


@pytest.mark.parametrize("backend", ["inprocess", "fmu"])
def test_sigint_raises_keyboard_interrupt_and_leaves_no_folder(tmp_path, backend, request):
    if backend == "fmu":
        request.getfixturevalue("built_fmus")
    out = tmp_path / "out"
    code = SCRIPT.format(quick=str(ROOT / "scenarios" / "quick.yaml"), backend=backend, out=str(out))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    stderr: list[str] = []
    reader = threading.Thread(target=lambda: stderr.extend(iter(lambda: proc.stderr.read(1), "")), daemon=True)
    reader.start()
    deadline = time.monotonic() + HANG_BOUND_S
    while not re.search(STEPPING, "".join(stderr)):
        assert proc.poll() is None, f"exited {proc.returncode} early: {''.join(stderr)}"
        assert time.monotonic() < deadline, "".join(stderr)
        time.sleep(0.05)
    assert [p.name for p in tmp_path.iterdir() if ".partial-" in p.name]   # the run is staging its folder
    os.kill(proc.pid, signal.SIGINT)
    stdout = proc.stdout.read()
    assert proc.wait(timeout=HANG_BOUND_S) == 42, (stdout, "".join(stderr))
    reader.join(timeout=HANG_BOUND_S)
    assert stdout.strip() == "KeyboardInterrupt raised"
    assert "fmi2" not in "".join(stderr) and "Traceback" not in "".join(stderr)
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_sigint_inside_a_model_call_is_raised_when_the_call_has_returned(tmp_path, monkeypatch):
    """The deferral itself (a real FMU's call is too short to hit every time): a SIGINT sent from
    inside the thermal side's step must not interrupt that step; simulate raises KeyboardInterrupt
    after it, before the next one, and writes nothing."""
    import ballscrew_cosim as bc
    from ballscrew_cosim import run as run_module
    from ballscrew_cosim.coupling.inprocess import InProcessThermal

    calls: list[str] = []

    class SignalInStep(InProcessThermal):
        def step(self, time_s: float, step_s: float) -> None:
            if not calls:
                os.kill(os.getpid(), signal.SIGINT)   # delivered at the next bytecode, i.e. inside this call
            super().step(time_s, step_s)
            calls.append("returned")

    real = run_module.make_sides

    def make(scenario, backend):
        thermal, mechanical, info = real(scenario, backend)
        thermal.__class__ = SignalInStep
        return thermal, mechanical, info

    monkeypatch.setattr(run_module, "make_sides", make)
    scenario = bc.load_scenario(ROOT / "scenarios" / "quick.yaml")
    with pytest.raises(KeyboardInterrupt):
        bc.simulate(scenario, backend="inprocess", out=tmp_path / "out")
    assert calls == ["returned"]          # the step that received the signal finished; no further step ran
    assert not (tmp_path / "out").exists() and not [p for p in tmp_path.iterdir() if ".partial-" in p.name]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler   # pytest's own handler is back
