"""Bad calls to the FMI 3.0 FMUs through FMPy's FMU3Slave (issue 14): the statuses and messages the
FMI 2.0 tests ask of the FMI 2.0 FMUs (test_fmu_robustness.py, test_fmu_conformance.py), never a
dead host; no leak over 500 instantiate / step / free cycles.

The expected statuses are those of the FMI 3.0 standard: a step that cannot be made is fmi3Discard
or fmi3Error (§4.2.1 fmi3DoStep), an unknown value reference or a variable of another type is
fmi3Error (§2.2.6); each message is matched against the input, value reference or type it must name.
The instances are opened by the master's backend (:class:`FmuInstance`: parameters, initialisation)
and probed through its FMU3Slave (``instance.fmu``) with raw calls, whose statuses FMPy raises as
FMICallException.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.fmu import CYCLES, MEMORY_BOUND_KIB, SOLVE_EVERY, fmus_of_version, rss_kib

from ballscrew_cosim.coupling.fmu_parameters import mechanical_parameters_fmi, thermal_parameters_fmi
from ballscrew_cosim.fmi.backend import FmuInstance

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
NAMES = ("BallScrewThermal", "BallScrewMechanical")
PROBE_OUTPUT = {"BallScrewThermal": "T1", "BallScrewMechanical": "preload_force"}
"""A Float64 output read after every bad call: it must still be readable and finite."""


@pytest.fixture(scope="module")
def fmus3() -> dict:
    return fmus_of_version(3)


def _open(fmus3, quick_scenario, name: str) -> FmuInstance:
    inst = FmuInstance(fmus3[name], name)
    assert inst.md.fmiVersion == "3.0"
    params = thermal_parameters_fmi if name == "BallScrewThermal" else mechanical_parameters_fmi
    inst.set_parameters(params(quick_scenario))
    return inst


@pytest.fixture()
def opened(fmus3, quick_scenario):
    """Instances by name, parameters set, not initialised; closed afterwards."""
    made = []

    def open_(name: str) -> FmuInstance:
        made.append(_open(fmus3, quick_scenario, name))
        return made[-1]

    yield open_
    for inst in made:
        inst.close()


def call(inst: FmuInstance, fn, *args) -> tuple[int, object, list[str]]:
    """(status, value, messages of status Discard or worse logged during the call) of a raw FMPy call."""
    from fmpy.fmi1 import FMICallException

    before = len(inst.log.messages)
    try:
        value, status = fn(*args), OK
    except FMICallException as exc:
        value, status = None, exc.status
    return status, value, [text for s, text in inst.log.messages[before:] if s >= DISCARD]


def probe(inst: FmuInstance, name: str) -> float:
    """The probe output, read with a raw fmi3GetFloat64 that must succeed."""
    status, value, errors = call(inst, inst.fmu.getFloat64, [inst.vr[PROBE_OUTPUT[name]]])
    assert status == OK and not errors, (status, errors)
    return value[0]


def step(inst: FmuInstance, t: float, h: float) -> tuple[int, object, list[str]]:
    return call(inst, inst.fmu.doStep, t, h)


def _set_thermal_inputs(inst: FmuInstance, ambient: float = 293.15, torques: np.ndarray | None = None) -> None:
    torques = np.full(inst.calls.size(inst.variables["nut_friction_curve.torque"]), 0.3) if torques is None else torques
    inst.fmu.setFloat64([inst.vr["nut_friction_curve.torque"], inst.vr["ambient_temperature"]],
                        list(torques) + [ambient])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_scalar_input_is_refused_naming_it_and_the_instance_survives(opened, bad):
    thermal = opened("BallScrewThermal")
    thermal.initialize()
    _set_thermal_inputs(thermal, ambient=bad)  # internal-cycle mode (thermal_parameters_fmi): ambient is read
    status, _, errors = step(thermal, 0.0, 1.0)
    text = " ".join(errors)
    assert status in (DISCARD, ERROR) and "ambient_temperature" in text and "allowed: a finite number" in text, \
        (status, errors)
    _set_thermal_inputs(thermal)
    assert step(thermal, 0.0, 1.0)[0] == OK  # usable again; the refused step did not advance the time
    # source: the initial temperature 293.15 K (quick.yaml: 20 degC) and a heated spindle; a finite rise
    assert 293.15 <= probe(thermal, "BallScrewThermal") < 400.0


def test_non_finite_array_element_is_refused_naming_the_element(opened):
    """One element of the thermal FMU's friction curve input (an FMI 3 array) set to inf: the
    message names the element with its FMI 2 index, ``nut_friction_curve.torque[3]``."""
    thermal = opened("BallScrewThermal")
    thermal.initialize()
    torques = np.full(thermal.calls.size(thermal.variables["nut_friction_curve.torque"]), 0.3)
    torques[2] = math.inf
    _set_thermal_inputs(thermal, torques=torques)
    status, _, errors = step(thermal, 0.0, 1.0)
    assert status in (DISCARD, ERROR) and any("nut_friction_curve.torque[3] = inf" in e for e in errors), \
        (status, errors)
    _set_thermal_inputs(thermal)
    assert step(thermal, 0.0, 1.0)[0] == OK


def test_mechanical_non_finite_temperature_element_is_refused_and_recovers(opened):
    mechanical = opened("BallScrewMechanical")
    mechanical.initialize()
    vr = mechanical.vr["nut.T"]
    temperatures = np.full(mechanical.calls.size(mechanical.variables["nut.T"]), 293.15)
    temperatures[2] = math.nan
    mechanical.fmu.setFloat64([vr], list(temperatures))
    status, _, errors = step(mechanical, 0.0, 1.0)
    assert status in (DISCARD, ERROR) and any("nut.T[3] = nan" in e for e in errors), (status, errors)
    assert math.isnan(mechanical.fmu.getFloat64([mechanical.vr["displacement"]])[0])
    assert mechanical.fmu.getInt32([mechanical.vr["solver_status"]]) == [1]
    temperatures[2] = 293.15
    mechanical.fmu.setFloat64([vr], list(temperatures))
    assert step(mechanical, 0.0, 1.0)[0] == OK  # the discarded step did not advance the FMU's time
    assert mechanical.fmu.getInt32([mechanical.vr["solver_status"]]) == [0]
    # source: displacement is 0 at the cold preloaded unloaded state (its definition, docs/fmu.md);
    # cold (the initial temperature everywhere) and unloaded here; 1e-9 m is the Newton force criterion's reach
    assert abs(mechanical.fmu.getFloat64([mechanical.vr["displacement"]])[0]) < 1e-9


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("h", [0.0, -1.0, math.nan])
def test_zero_negative_or_nan_step_is_refused_and_the_instance_survives(opened, name, h):
    inst = opened(name)
    inst.initialize()
    status, _, errors = step(inst, 0.0, h)
    assert status in (DISCARD, ERROR) and any("communication step size" in e for e in errors), (status, errors)
    assert step(inst, 0.0, 1.0)[0] == OK
    assert math.isfinite(probe(inst, name))


@pytest.mark.parametrize("name", NAMES)
def test_step_before_initialisation_is_refused(opened, name):
    inst = opened(name)
    status, _, errors = step(inst, 0.0, 1.0)
    assert status in (DISCARD, ERROR) and any("before a successful initialisation" in e for e in errors), \
        (status, errors)


@pytest.mark.parametrize("name", NAMES)
def test_step_must_start_at_the_fmu_time(opened, name):
    """FMI 3.0 §4.2.1: a step starts where the last one ended (within the guard's relative
    tolerance); a step elsewhere is refused naming both times and the instance steps on."""
    inst = opened(name)
    inst.initialize()
    assert step(inst, 0.0, 1.0)[0] == OK  # now at 1
    for t in (5.0, 0.0):  # a step skipped, and backwards
        status, _, errors = step(inst, t, 1.0)
        text = " ".join(errors)
        assert status in (DISCARD, ERROR) and f"currentCommunicationPoint = {t}" in text and "1.0" in text, \
            (t, status, errors)
    assert step(inst, 1.0, 1.0)[0] == OK
    assert math.isfinite(probe(inst, name))


def _bad_calls(inst: FmuInstance) -> list[tuple[str, object, list, list[str]]]:
    """(label, FMPy method, arguments, words the message must contain): an unknown value reference
    in a get and a set, a variable of each other type, a set of an output, a get and a set of an
    array with the wrong number of values (``nValues``)."""
    fmu, variables = inst.fmu, inst.variables
    unknown = max(inst.vr.values()) + 1000
    real = inst.vr[PROBE_OUTPUT[inst.md.modelName]]
    integer = next(v for v in variables.values() if v.type == "Int32")
    array = next(v for v in variables.values() if v.type == "Float64" and v.causality == "input" and v.dimensions)
    size = inst.calls.size(array)
    return [
        ("get unknown", fmu.getFloat64, [[unknown]], ["fmi3GetFloat64", str(unknown), "unknown"]),
        ("set unknown", fmu.setFloat64, [[unknown], [1.5]], ["fmi3SetFloat64", str(unknown), "unknown"]),
        ("getInt32 of Float64", fmu.getInt32, [[real]], ["fmi3GetInt32", str(real), "Float64"]),
        ("getBoolean of Float64", fmu.getBoolean, [[real]], ["fmi3GetBoolean", str(real), "Float64"]),
        ("getString of Float64", fmu.getString, [[real]], ["fmi3GetString", str(real), "Float64"]),
        ("getFloat64 of Int32", fmu.getFloat64, [[integer.valueReference]],
         ["fmi3GetFloat64", str(integer.valueReference), integer.name, "Int32"]),
        ("set an output", fmu.setFloat64, [[real], [1.5]], ["fmi3SetFloat64", str(real), "output"]),
        ("set an array short", fmu.setFloat64, [[array.valueReference], [300.0] * 3],
         ["fmi3SetFloat64", "nValues = 3", str(size)]),
        ("get an array short", fmu.getFloat64, [[array.valueReference], 3], ["fmi3GetFloat64", "nValues = 3", str(size)]),
    ]


@pytest.mark.parametrize("name", NAMES)
def test_unknown_reference_or_wrong_type_is_an_error_naming_them_and_the_instance_survives(opened, name):
    inst = opened(name)
    inst.initialize()
    problems = []
    for label, fn, args, words in _bad_calls(inst):
        status, _, errors = call(inst, fn, *args)
        text = " ".join(errors)
        if status != ERROR or not all(w in text for w in words):
            problems.append((label, status, text, words))
        if not math.isfinite(probe(inst, name)):
            problems.append((label, "probe not finite afterwards"))
    assert step(inst, 0.0, 1.0)[0] == OK and math.isfinite(probe(inst, name))
    assert not problems, problems




@pytest.mark.parametrize("name", NAMES)
def test_500_instantiate_step_free_cycles(fmus3, quick_scenario, name):
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    path = fmus3[name]
    md = read_model_description(str(path))
    unzip = extract(str(path))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=name, instanceName="cycle")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    out = vr[PROBE_OUTPUT[name]]
    params = thermal_parameters_fmi(quick_scenario) if name == "BallScrewThermal" else {}
    start = None
    try:
        for i in range(CYCLES + 20):
            if i == 20:
                start = rss_kib()
            fmu.instantiate(logMessage=lambda *args: None)
            if params:
                fmu.setFloat64([vr["time_increment"]], [params["time_increment"]])
            fmu.enterInitializationMode(startTime=0.0)
            fmu.exitInitializationMode()
            if i % SOLVE_EVERY[name] == 0:
                fmu.doStep(0.0, 1.0)
                assert math.isfinite(fmu.getFloat64([out])[0])
            fmu.terminate()
            fmu.fmi3FreeInstance(fmu.component)
        growth = rss_kib() - start
    finally:
        fmu.freeLibrary()
    assert growth < MEMORY_BOUND_KIB, f"RSS grew by {growth} KiB over {CYCLES} cycles"
