"""Fuzzer of the FMI calls: random FMI 2.0 and 3.0 call sequences on both FMUs, each run
by the native C host (tests/fmu/native/fmi2_driver.c or fmi3_driver.c, script mode) in its own
process with an empty environment, so a crash of the host is seen as a death by a signal and a hang
as a timeout.

Sequences: instantiate (the right GUID, another one, NULL), setupExperiment with odd start times,
enter / exit initialisation in any order, fmi2Set* / fmi2Get* of random value references of every
type (known ones of the right and of another type, 0, unknown ones) with extreme values (NaN, inf,
1e308, negative, NULL strings...), fmi2DoStep at the FMU's time or elsewhere with steps of 0,
negative, NaN, tiny and huge sizes, get / set / free / serialise / deserialise the FMU state (also
bytes that are no state), reset, terminate, free, and calls on an instance the host has freed
(``freeKeep``: free, then go on calling with the freed handle, a second free included), which no
host may make but the loader detects. Excluded: calls on an instance never made (a refused
instantiate: NULL, which the FMU cannot tell from a host that checks nothing).

Property (FMI 2.0 §2.1.3; an FMU never crashes its host): the process exits by itself with code 0 within
:data:`TIMEOUT_S`; every call returns fmi2OK, fmi2Warning, fmi2Discard or fmi2Error (never
fmi2Fatal: our FMUs have no state shared between instances that a call could corrupt); every
fmi2Discard or fmi2Error comes with a log message of that severity, logged during that call; a
call on a freed instance returns fmi2Error and the loader says so on stderr (the host's logger
belonged to the freed instance).

Budget: ``helpers.fuzz`` profiles. CI: derandomised, 6 sequences (FMI 3.0: 4) of up to 14 calls per FMU (5 to
30 s in all, depending on the machine's load); ``pytest --fuzz-long --timeout=0``: 240 per FMU
(about 30 min; the project's 600 s pytest-timeout per test would stop it).
"""
from __future__ import annotations

import subprocess

import pytest
from helpers.fmi_calls import (
    DISCARD,
    ERROR,
    FMU_NAMES,
    OK,
    run_script,
    script_driver,
    script_driver3,
    unpacked_fmus,
    unpacked_fmus3,
)
from helpers.fuzz import examples
from hypothesis import given, settings
from hypothesis import strategies as st

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

__all__ = ["script_driver", "script_driver3", "unpacked_fmus", "unpacked_fmus3"]  # fixtures used here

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
PLAIN = ["enter", "exit", "terminate", "reset", "getState", "setState", "freeState", "serialize", "deserialize",
         "deserializeText garbage", "deserializeText %s%n"]
STALE = "not a live instance"
"""What the loader writes on stderr for a call on a freed instance."""


@st.composite
def call_sequences(draw, fmu):
    """Script lines for one process: instantiate first; after a free or a refused instantiate the
    next call is an instantiate again (no call on a NULL instance); after a ``freeKeep`` the calls go
    on with the freed handle until a free or an instantiate."""
    by_type = {t: [v.valueReference for v in fmu.variables.values() if v.type == t] for t in VALUES}
    unknown = max(v.valueReference for v in fmu.variables.values()) + 1
    lines, alive = [], False
    for _ in range(draw(st.integers(1, MAX_CALLS))):
        if not alive:
            guid = draw(st.sampled_from([fmu.guid] * 4 + ["0", "NULL"]))
            lines.append(f"instantiate {guid}")
            alive = guid == fmu.guid
            continue
        kind = draw(st.sampled_from(["set", "set", "get", "get", "step", "step", "setup", "plain", "plain", "free",
                                     "freeKeep", "instantiate"]))
        if kind in ("set", "get"):
            typ = draw(st.sampled_from(list(VALUES)))
            own = by_type[typ] or [unknown]
            vr = draw(st.one_of(st.sampled_from(own), st.sampled_from(own), st.sampled_from([r for refs in by_type.values() for r in refs]),
                                st.sampled_from([0, unknown, 2**32 - 1])))
            tail = f" {draw(st.sampled_from(VALUES[typ]))}" if kind == "set" else ""
            lines.append(f"{kind}{typ} {vr}{tail}")
        elif kind == "step":
            lines.append(f"step {draw(st.sampled_from(TIMES))} {draw(st.sampled_from(STEPS))}")
        elif kind == "setup":
            lines.append(f"setup {draw(st.sampled_from(STARTS))}")
        elif kind == "plain":
            lines.append(draw(st.sampled_from(PLAIN)))
        elif kind == "freeKeep":
            lines.append("freeKeep")  # the handle stays: the next calls use a freed instance
        elif kind == "instantiate":
            lines.append(f"instantiate {fmu.guid}")  # a new instance (the old one, if live, stays live)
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
    freed, stale_calls = False, 0  # freed: the driver's handle is a freed instance
    for line, call in zip(lines, run.calls):
        assert OK <= call.status <= ERROR, f"{line}: status {call.status}; {context}"
        command = line.split()[0]
        if freed and command != "instantiate":
            stale_calls += 1  # a free / freeKeep of it is void (reported 0), every other call fmi2Error
            assert command in ("free", "freeKeep") or call.status == ERROR, f"{line} on a freed instance; {context}"
        elif call.status in (DISCARD, ERROR):
            assert any(status >= DISCARD for status, _ in call.messages), \
                f"{line}: status {call.status} without an error message; {context}"
        freed = command == "freeKeep" or (freed and command not in ("free", "instantiate"))
    assert stale_calls == 0 or run.stderr.count(STALE) == stale_calls, f"one message per refused call; {context}"


@pytest.mark.parametrize("name", FMU_NAMES)
def test_random_fmi_call_sequences_never_crash_hang_or_fail_silently(script_driver, unpacked_fmus, name):
    fmu = unpacked_fmus[name]

    @settings(max_examples=examples(6))
    @given(call_sequences(fmu))
    def sequences(lines):
        check_property(fmu, lines, script_driver)

    sequences()


FMI3_TYPES = {"Float64": REAL_VALUES, "Int32": INTEGER_VALUES, "Boolean": BOOLEAN_VALUES, "String": STRING_VALUES}
PLAIN3 = ["exit", "terminate", "reset", "getState", "setState", "freeState", "serialize", "deserialize",
          "deserializeText garbage"]


def _count(var) -> int:
    return int(var.dimensions[0].start) if var.dimensions else 1


@st.composite
def call_sequences3(draw, fmu):
    """FMI 3.0 script lines (tests/fmu/native/fmi3_driver.c): the lifecycle, Float64 get / set with
    the right and a wrong nValues, the other types, steps, FMU states, free and calls after free."""
    by_type = {t: [v for v in fmu.variables.values() if v.type == t] for t in FMI3_TYPES}
    lines, alive = [], False
    for _ in range(draw(st.integers(1, MAX_CALLS))):
        if not alive:
            guid = draw(st.sampled_from([fmu.guid] * 4 + ["0", "NULL"]))
            lines.append(f"instantiate {guid}")
            alive = guid == fmu.guid
            continue
        kind = draw(st.sampled_from(["set", "get", "step", "step", "enter", "plain", "plain", "free", "freeKeep",
                                     "instantiate"]))
        if kind in ("set", "get"):
            typ = draw(st.sampled_from(list(FMI3_TYPES)))
            var = draw(st.sampled_from(by_type[typ] or by_type["Float64"]))
            if typ == "Float64" or not by_type[typ]:
                n = draw(st.sampled_from([_count(var)] * 3 + [_count(var) + 1, max(_count(var) - 1, 0)]))
                tail = f" {draw(st.sampled_from(REAL_VALUES))}" if kind == "set" else ""
                lines.append(f"{kind}Float64 {var.valueReference} {n}{tail}")
            else:
                tail = f" {draw(st.sampled_from(FMI3_TYPES[typ]))}" if kind == "set" else ""
                lines.append(f"{kind}{typ} {var.valueReference}{tail}")
        elif kind == "step":
            lines.append(f"step {draw(st.sampled_from(TIMES))} {draw(st.sampled_from(STEPS))}")
        elif kind == "enter":
            lines.append(f"enter {draw(st.sampled_from(STARTS))}")
        elif kind == "plain":
            lines.append(draw(st.sampled_from(PLAIN3)))
        elif kind == "instantiate":
            lines.append(f"instantiate {fmu.guid}")
        else:
            lines.append(kind)
            alive = kind == "freeKeep"  # the freed handle stays in use
    if alive and draw(st.booleans()):
        lines.append("free")
    return lines


@pytest.mark.parametrize("name", FMU_NAMES)
def test_random_fmi3_call_sequences_never_crash_hang_or_fail_silently(script_driver3, unpacked_fmus3, name):
    """The same property for the FMI 3.0 FMUs in the FMI 3.0 C host (fmi3Error for a call on a freed
    instance, fmi3Discard / fmi3Error always with a message)."""
    fmu = unpacked_fmus3[name]

    @settings(max_examples=examples(4))
    @given(call_sequences3(fmu))
    def sequences(lines):
        check_property(fmu, lines, script_driver3)

    sequences()
