"""Fuzzer of the FMI calls (issue 13): random FMI 2.0 call sequences on both FMUs, each run by the
native C host (tests/fmu/native/fmi2_driver.c, script mode) in its own process with an empty
environment, so a crash of the host is seen as a death by a signal and a hang as a timeout.

Sequences: instantiate (the right GUID, another one, NULL), setupExperiment with odd start times,
enter / exit initialisation in any order, fmi2Set* / fmi2Get* of random value references of every
type (known ones of the right and of another type, 0, unknown ones) with extreme values (NaN, inf,
1e308, negative, NULL strings...), fmi2DoStep at the FMU's time or elsewhere with steps of 0,
negative, NaN, tiny and huge sizes, get / set / free / serialise / deserialise the FMU state,
reset, terminate, free. Excluded: calls on an instance the host has freed (or never got: a refused
instantiate), which no host may make and no FMU can detect.

Property (FMI 2.0 §2.1.3 and issue 13): the process exits by itself with code 0 within
:data:`TIMEOUT_S`; every call returns fmi2OK, fmi2Warning, fmi2Discard or fmi2Error (never
fmi2Fatal: our FMUs have no state shared between instances that a call could corrupt); every
fmi2Discard or fmi2Error comes with a log message of that severity, logged during that call.

Budget: ``helpers.fuzz`` profiles. CI: derandomised, 6 sequences of up to 14 calls per FMU (5 to
30 s in all, depending on the machine's load); ``pytest --fuzz-long --timeout=0``: 240 per FMU
(about 30 min; the project's 600 s pytest-timeout per test would stop it).
"""
from __future__ import annotations

import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers.fmi_calls import DISCARD, ERROR, FMU_NAMES, OK, run_script, script_driver, unpacked_fmus
from helpers.fuzz import examples

__all__ = ["script_driver", "unpacked_fmus"]  # fixtures used here

TIMEOUT_S = 120.0
"""Bound of one sequence's process: start-up (~1 s), a thermal initialisation (a few s) and a few
failing mechanical solves (~10 s each on this machine) fit well within it."""
MAX_CALLS = 14

REAL_VALUES = ["0", "1", "-1", "293.15", "1e308", "-1e308", "nan", "inf", "-inf", "1e-300", "0.5", "104.7", "5000"]
INTEGER_VALUES = ["0", "1", "-1", "3", "2147483647", "-2147483648"]
BOOLEAN_VALUES = ["0", "1", "2", "-1"]
STRING_VALUES = ["x", "NULL", "interpolation", "weighted_mean", "static_explicit", "/nonexistent/rig.yaml", "%s%n"]
VALUES = {"Real": REAL_VALUES, "Integer": INTEGER_VALUES, "Boolean": BOOLEAN_VALUES, "String": STRING_VALUES}
TIMES = ["now", "now", "now", "0", "-1", "nan", "inf", "1e300"]
STEPS = ["1", "1", "10", "0.001", "0", "-1", "nan", "inf", "1e-12", "1e12", "1e300"]
STARTS = ["0", "0", "10", "-5", "nan", "1e300"]
PLAIN = ["enter", "exit", "terminate", "reset", "getState", "setState", "freeState", "serialize", "deserialize"]


@st.composite
def call_sequences(draw, fmu):
    """Script lines for one process: instantiate first; after a free or a refused instantiate the
    next call is an instantiate again (no call on a NULL or freed instance)."""
    by_type = {t: [v.valueReference for v in fmu.variables.values() if v.type == t] for t in VALUES}
    unknown = max(v.valueReference for v in fmu.variables.values()) + 1
    lines, alive = [], False
    for _ in range(draw(st.integers(1, MAX_CALLS))):
        if not alive:
            guid = draw(st.sampled_from([fmu.guid] * 4 + ["0", "NULL"]))
            lines.append(f"instantiate {guid}")
            alive = guid == fmu.guid
            continue
        kind = draw(st.sampled_from(["set", "set", "get", "get", "step", "step", "setup", "plain", "plain", "free"]))
        if kind in ("set", "get"):
            typ = draw(st.sampled_from(list(VALUES)))
            own = by_type[typ] or [unknown]
            vr = draw(st.one_of(st.sampled_from(own), st.sampled_from(own), st.sampled_from(sum(by_type.values(), [])),
                                st.sampled_from([0, unknown, 2**32 - 1])))
            tail = f" {draw(st.sampled_from(VALUES[typ]))}" if kind == "set" else ""
            lines.append(f"{kind}{typ} {vr}{tail}")
        elif kind == "step":
            lines.append(f"step {draw(st.sampled_from(TIMES))} {draw(st.sampled_from(STEPS))}")
        elif kind == "setup":
            lines.append(f"setup {draw(st.sampled_from(STARTS))}")
        elif kind == "plain":
            lines.append(draw(st.sampled_from(PLAIN)))
        else:
            lines.append("free")
            alive = False
    if alive and draw(st.booleans()):
        lines.append("free")
    return lines


def check_property(fmu, lines: list[str], driver) -> None:
    try:
        run = run_script(driver, fmu, lines, timeout_s=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{fmu.id}: no exit within {TIMEOUT_S} s (a hang) for the calls {lines}")
    context = f"{fmu.id} calls {lines}: stderr {run.stderr[-1500:]!r}"
    assert run.returncode == 0, f"exit code {run.returncode} (negative: killed by that signal); {context}"
    assert len(run.calls) == len(lines), f"{len(run.calls)} of {len(lines)} calls returned; {context}"
    for line, call in zip(lines, run.calls):
        assert OK <= call.status <= ERROR, f"{line}: status {call.status}; {context}"
        if call.status in (DISCARD, ERROR):
            assert any(status >= DISCARD for status, _ in call.messages), \
                f"{line}: status {call.status} without an error message; {context}"


@pytest.mark.parametrize("name", FMU_NAMES)
def test_random_fmi_call_sequences_never_crash_hang_or_fail_silently(script_driver, unpacked_fmus, name):
    fmu = unpacked_fmus[name]

    @settings(max_examples=examples(6))
    @given(call_sequences(fmu))
    def sequences(lines):
        check_property(fmu, lines, script_driver)

    sequences()
