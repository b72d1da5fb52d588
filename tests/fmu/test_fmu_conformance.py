"""FMI 2.0 conformance of both FMUs at their C boundary, through the native C host
(tests/fmu/native/fmi2_driver.c, script mode) in a child process with an empty environment:

- an unknown value reference or a variable of another type, in every fmi2Get* / fmi2Set*, is
  fmi2Error with a message naming the value reference and the types, and later calls still work;
- fmi2Instantiate checks the GUID;
- fmi2DoStep must be at the FMU's time (FMI 2.0 §4.2.2: currentCommunicationPoint of step i+1 is
  that of step i plus its communicationStepSize);
- fmi2ExitInitializationMode refuses a non-finite or non-positive parameter;
- a step whose outputs would not be finite is an error, not OK with NaN outputs.

The expected statuses are those the FMI 2.0 standard prescribes (fmi2Error: "the FMU encountered an
error"; fmi2Fatal only when every instance is corrupted); each message is matched against the value
reference, type or parameter it must name.
"""
from __future__ import annotations

import math

import pytest
from helpers.fmi_calls import DISCARD, ERROR, FMU_NAMES, OK, initialised, run_script, script_driver, unpacked_fmus

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.fmu]

__all__ = ["script_driver", "unpacked_fmus"]  # fixtures used here

TYPES = ("Real", "Integer", "Boolean", "String")
PROBE_OUTPUT = {"BallScrewThermal": "T1", "BallScrewMechanical": "preload_force"}
"""A Real output read after every bad call: it must still be readable and finite."""


def _first_of_type(fmu, kind: str):
    return next((v for v in fmu.variables.values() if v.type == kind), None)


def _bad_calls(fmu) -> list[tuple[str, list[str]]]:
    """(script line, words the message must contain) for every get/set type: an unknown value
    reference, a variable of each other type, and a set of a Real output."""
    unknown = max(v.valueReference for v in fmu.variables.values()) + 1000
    value = {"Real": "1.5", "Integer": "1", "Boolean": "1", "String": "x"}
    calls = []
    for kind in TYPES:
        for op in ("get", "set"):
            tail = f" {value[kind]}" if op == "set" else ""
            calls.append((f"{op}{kind} {unknown}{tail}", [f"fmi2{op.capitalize()}{kind}", str(unknown), "unknown"]))
            for other in TYPES:
                var = _first_of_type(fmu, other)
                if other != kind and var is not None:
                    calls.append((f"{op}{kind} {var.valueReference}{tail}",
                                  [f"fmi2{op.capitalize()}{kind}", str(var.valueReference), var.name, other, kind]))
    output = fmu.variables[PROBE_OUTPUT[fmu.id]]
    calls.append((f"setReal {output.valueReference} 1.5", ["fmi2SetReal", str(output.valueReference), "output"]))
    return calls


@pytest.mark.parametrize("name", FMU_NAMES)
def test_unknown_reference_or_wrong_type_is_an_error_naming_them_and_the_instance_survives(
        script_driver, unpacked_fmus, name):
    fmu = unpacked_fmus[name]
    probe = f"getReal {fmu.vr(PROBE_OUTPUT[name])}"
    bad = _bad_calls(fmu)
    lines = initialised(fmu)
    for line, _ in bad:
        lines += [line, probe]
    lines += ["step 0 1", probe]
    run = run_script(script_driver, fmu, lines)
    assert run.returncode == 0, run.stderr[-2000:]
    calls = run.calls[len(initialised(fmu)):]
    assert len(calls) == 2 * len(bad) + 2, run.stderr[-2000:]
    problems = []
    for i, (line, words) in enumerate(bad):
        call, after = calls[2 * i], calls[2 * i + 1]
        text = " ".join(call.errors())
        if call.status != ERROR or not all(w in text for w in words):
            problems.append((line, call.status, text, words))
        if after.status != OK or not math.isfinite(float(after.value)):
            problems.append((line, "next valid call", after.status, after.value, after.errors()))
    step, last = calls[-2:]
    assert step.status == OK and last.status == OK and math.isfinite(float(last.value)), (step, last)
    assert not problems, problems


@pytest.mark.parametrize("name", FMU_NAMES)
def test_wrong_or_null_guid_is_refused_naming_both(script_driver, unpacked_fmus, name):
    fmu = unpacked_fmus[name]
    run = run_script(script_driver, fmu, ["instantiate not-our-guid", "instantiate NULL"] + initialised(fmu)
                     + ["step 0 1"])
    statuses = [c.status for c in run.calls]
    assert run.returncode == 0 and statuses == [ERROR, ERROR, OK, OK, OK, OK, OK], (statuses, run.stderr[-2000:])
    wrong, null = (" ".join(c.errors()) for c in run.calls[:2])
    assert "not-our-guid" in wrong and fmu.guid in wrong, wrong
    assert "NULL" in null and fmu.guid in null, null


@pytest.mark.parametrize("name", FMU_NAMES)
def test_step_must_start_at_the_fmu_time(script_driver, unpacked_fmus, name):
    """FMI 2.0 §4.2.2: the communication point of a step is the previous one plus its step size.
    Accepted within the relative tolerance 1e-9 of max(|t|, h) (ballscrew_slave.guard)."""
    fmu = unpacked_fmus[name]
    script = [f"instantiate {fmu.guid}", "setup 10", "enter", "exit",
              ("step 0 1", ERROR),             # the start time is 10
              ("step 10 1", OK),               # now 11
              ("step 10 1", ERROR),            # backwards
              ("step nan 1", ERROR),
              ("step 12 1", ERROR),            # a step skipped
              ("step 11.000000005 1", OK),     # |dt| = 5e-9 <= 1e-9 * 11: round-off, accepted; now 12.000000005
              ("step 12 1", OK),               # |dt| = 5e-9: accepted; now 13
              ("step 13.0001 1", ERROR),       # |dt| = 1e-4 > 1.3e-8
              ("getState", OK), ("step 13 1", OK), ("setState", OK),  # the state holds the time: 13 again
              ("step 14 1", ERROR), ("step 13 1", OK)]
    lines = [s if isinstance(s, str) else s[0] for s in script]
    run = run_script(script_driver, fmu, lines)
    assert run.returncode == 0, run.stderr[-2000:]
    checked = [(line, want, call.status, call.errors()) for (line, want), call in
               zip([s for s in script if not isinstance(s, str)], run.calls[4:])]
    wrong = [c for c in checked if c[1] != c[2] or (c[1] == ERROR and not c[3])]
    assert len(checked) == len(script) - 4 and not wrong, wrong
    backwards = " ".join(checked[2][3])
    assert "currentCommunicationPoint = 10.0" in backwards and "11.0" in backwards, backwards


def _parameters(fmu, kind: str) -> list:
    return [v for v in fmu.variables.values() if v.causality == "parameter" and v.type == kind]


def _exit_status(script_driver, fmu, settings: list[list[str]]) -> list:
    """For each list of set-lines: (the exit call, the set calls) on a fresh instance."""
    lines = []
    for sets in settings:
        lines += [f"instantiate {fmu.guid}"] + sets + ["setup 0", "enter", "exit", "free"]
    run = run_script(script_driver, fmu, lines)
    assert run.returncode == 0, run.stderr[-2000:]
    out, calls = [], iter(run.calls)
    for sets in settings:
        block = [next(calls) for _ in range(len(sets) + 5)]
        out.append((block[-2], block[1:1 + len(sets)]))
    return out


@pytest.mark.parametrize("name", FMU_NAMES)
def test_non_finite_real_parameter_fails_initialisation_naming_it(script_driver, unpacked_fmus, name):
    fmu = unpacked_fmus[name]
    params = _parameters(fmu, "Real")
    assert params
    results = _exit_status(script_driver, fmu, [[f"setReal {p.valueReference} {bad}"] for p in params
                                                for bad in ("nan", "inf")])
    wrong = [(p.name, c.status, c.errors()) for p, (c, _) in zip([p for p in params for _ in range(2)], results)
             if c.status != ERROR or not any(p.name in e for e in c.errors())]
    assert not wrong, wrong


POSITIVE_PARAMETERS = {
    "BallScrewThermal": ["fix_bearing_factor", "loose_bearing_factor", "nut_screw_factor", "internal_conduction",
                         "alpha_bearings_spindle", "alpha_bearings_supports", "alpha_sink", "alpha_nut_screw",
                         "alpha_nut_counternut", "alpha_nut_socket", "alpha_socket_support", "time_increment",
                         "initial_temperature"],
    "BallScrewMechanical": ["preload", "ambient_temperature", "initial_temperature", "minimum_nodes", "load_steps"],
}
"""Parameters that must be > 0 (docs/fmu.md: factors, conductances W/(m2.K), an increment in s,
temperatures in K, a spacer preload in N, counts of nodes and load steps); those the FMU has (the
variable set changes with the models)."""


@pytest.mark.parametrize("name", FMU_NAMES)
def test_non_positive_parameter_fails_initialisation_naming_it(script_driver, unpacked_fmus, name):
    fmu = unpacked_fmus[name]
    names = [n for n in POSITIVE_PARAMETERS[name] if n in fmu.variables]
    assert len(names) >= 4, names
    settings = [[f"set{fmu.variables[n].type} {fmu.vr(n)} {bad}"] for n in names for bad in ("0", "-1")]
    results = _exit_status(script_driver, fmu, settings)
    wrong = [(n, c.status, c.errors()) for n, (c, sets) in zip([n for n in names for _ in range(2)], results)
             if any(s.status != OK for s in sets) or c.status != ERROR or not any(n in e for e in c.errors())]
    assert not wrong, wrong


EXTREME_INPUTS = {"BallScrewThermal": ["spindle_speed", "nut_friction_torque", "ambient_temperature"],
                  "BallScrewMechanical": ["spindle.T[1]", "axial_load"]}
"""Inputs set to 1e308 one at a time. Two mechanical ones only: each failing solve takes 10 to 40 s
(the Newton loop of ballscrew_mechanical.model runs all its iterations and line-search halvings
on a NaN residual)."""


@pytest.mark.parametrize("name", FMU_NAMES)
def test_step_with_non_finite_outputs_is_an_error(script_driver, unpacked_fmus, name):
    """Inputs of 1e308 (finite, far outside the model): the step must not return OK with NaN or
    infinite outputs. Every probed step is either an error with a message, or OK with every Real
    output finite."""
    fmu = unpacked_fmus[name]
    outputs = [v for v in fmu.variables.values() if v.causality == "output" and v.type == "Real"]
    lines, t = initialised(fmu), 0
    for var in EXTREME_INPUTS[name]:
        start = fmu.variables[var].start
        lines += ["getState", f"setReal {fmu.vr(var)} 1e308", f"step {t} 1"]
        lines += [f"getReal {o.valueReference}" for o in outputs]
        lines += ["setState", f"setReal {fmu.vr(var)} {start}"]
    lines += [f"step {t} 1", f"getReal {fmu.vr(PROBE_OUTPUT[name])}"]
    run = run_script(script_driver, fmu, lines, timeout_s=600)  # a failing mechanical solve takes 10 to 40 s
    assert run.returncode == 0, run.stderr[-2000:]
    steps = [i for i, c in enumerate(run.calls) if c.command == "step"]
    failed = []
    for var, i in zip(EXTREME_INPUTS[name], steps):
        step = run.calls[i]
        values = [float(c.value) for c in run.calls[i + 1:i + 1 + len(outputs)]]
        if step.status == OK:
            bad = [(o.name, v) for o, v in zip(outputs, values) if not math.isfinite(v)]
            if bad:
                failed.append((var, "OK with non-finite outputs", bad[:3]))
        elif step.status not in (DISCARD, ERROR) or not step.errors():
            failed.append((var, step.status, step.errors()))
    assert not failed, failed
    last_step, last = run.calls[-2:]  # after restoring the state and the input: usable
    assert last_step.status == OK and last.status == OK and math.isfinite(float(last.value)), (last_step, last)


def test_zero_kelvin_inputs_fail_the_solve_but_not_the_step(script_driver, unpacked_fmus):
    """The one exception to the rule above (docs/fmu.md, SSP): FMPy's SSP runner connects 0 to every
    input before the first exchange. A coupling temperature <= 0 K is refused by the mechanical solve
    (solver_status = 1, NaN outputs, the error logged) but the step returns OK, or FMPy could not
    run the SSP at all (it raises on any doStep status above warning)."""
    fmu = unpacked_fmus["BallScrewMechanical"]
    lines = initialised(fmu) + [f"setReal {fmu.vr('spindle.T[1]')} 0", "step 0 1",
                                f"getInteger {fmu.vr('solver_status')}", f"getReal {fmu.vr('displacement')}",
                                f"setReal {fmu.vr('spindle.T[1]')} 293.15", "step 1 1",
                                f"getInteger {fmu.vr('solver_status')}"]
    run = run_script(script_driver, fmu, lines)
    _, step, status, disp, _, step2, status2 = run.calls[4:]
    assert step.status == OK and any("spindle.T[1] = 0.0 K; allowed: a temperature > 0 K" in e for e in step.errors())
    assert (status.status, status.value) == (OK, "1") and disp.value == "nan", (status, disp)
    assert step2.status == OK and status2.value == "0", (step2, status2)


@pytest.mark.parametrize("name", FMU_NAMES)
def test_a_freed_state_is_null_afterwards(script_driver, unpacked_fmus, name):
    """FMI 2.0 §2.1.8: fmi2FreeFMUstate "returns a null pointer in argument FMUstate", so a host that
    sets the same variable afterwards passes NULL (refused with a message), not freed memory (the
    fuzzer's crash: getState, freeState, setState killed the host by SIGSEGV)."""
    fmu = unpacked_fmus[name]
    run = run_script(script_driver, fmu, initialised(fmu) + ["getState", "freeState", "setState", "freeState",
                                                             "step 0 1"])
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    get, free, put, free_again, step = run.calls[4:]
    assert (get.status, free.status, free_again.status, step.status) == (OK, OK, OK, OK), run.calls
    assert put.status == ERROR and any("NULL FMU state" in e for e in put.errors()), put


def test_fmpy_simulate_fmu_of_the_fmu_file_passes_the_guid_check(built_fmus):
    """FMPy's simulate_fmu of a .fmu unpacks only resources/ and binaries/ (no modelDescription.xml):
    the loader reads the GUID from resources/model_guid.txt, so the documented FMPy use still runs."""
    import subprocess
    import sys

    code = ("import sys, math; from fmpy import simulate_fmu; "
            "r = simulate_fmu(sys.argv[1], stop_time=2.0, step_size=1.0, output=['preload_force']); "
            "print(len(r), all(math.isfinite(v) for v in r['preload_force']))")
    proc = subprocess.run([sys.executable, "-c", code, str(built_fmus["BallScrewMechanical"])],
                          capture_output=True, text=True, timeout=300, check=False)
    rows, finite = proc.stdout.split() if proc.returncode == 0 else ("0", "False")
    assert int(rows) >= 2 and finite == "True", (proc.stdout, proc.stderr[-2000:])  # t = 0 and later rows
