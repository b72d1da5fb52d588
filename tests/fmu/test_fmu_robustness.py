"""Bad calls to the FMUs of each FMI version through FMPy's FMU2Slave / FMU3Slave: an error status and
a log message naming what was wrong, never a dead host; no leak over 500 instantiate / step / free cycles.

The expected statuses are those of the standards: a step that cannot be made is Discard or Error
(FMI 2.0 §4.2.2 fmi2DoStep, FMI 3.0 §4.2.1 fmi3DoStep), an unknown value reference or a variable of
another type is Error; each message is matched against the input, value reference or type it must
name. The instances are opened by the master's backend (:class:`FmuInstance`: parameters,
initialisation) and probed through its FMPy slave (``instance.fmu``) with raw calls, whose statuses
FMPy raises as FMICallException.
"""
from __future__ import annotations

import gc
import math

import numpy as np
import pytest
from ballscrew_cosim.coupling.protocol import SolverFailure
from ballscrew_cosim.coupling.fmu_parameters import mechanical_parameters_fmi, thermal_parameters_fmi
from ballscrew_cosim.fmi.backend import FmuInstance
from helpers.fmu import CYCLES, MEMORY_BOUND_KIB, SOLVE_EVERY, rss_kib

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
NAMES = ("BallScrewThermal", "BallScrewMechanical")
PROBE_OUTPUT = {"BallScrewThermal": "T1", "BallScrewMechanical": "preload_force"}
"""A Real output read after every bad call: it must still be readable and finite."""
TYPE = {2: {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"},
        3: {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}}
"""FMI version -> kind -> the type in the FMI function names (fmi2GetReal, fmi3GetFloat64 ...)."""


def _open(fmus, quick_scenario, name: str, version: int) -> FmuInstance:
    inst = FmuInstance(fmus[name], name)
    assert inst.md.fmiVersion == f"{version}.0"
    params = thermal_parameters_fmi if name == "BallScrewThermal" else mechanical_parameters_fmi
    inst.set_parameters(params(quick_scenario))
    return inst


@pytest.fixture()
def opened(fmus, quick_scenario, version):
    """Instances by name, parameters set, not initialised; closed afterwards."""
    made = []

    def open_(name: str) -> FmuInstance:
        made.append(_open(fmus, quick_scenario, name, version))
        return made[-1]

    yield open_
    for inst in made:
        inst.close()


def _version(inst: FmuInstance) -> int:
    return int(inst.md.fmiVersion[0])


def fmi(inst: FmuInstance, action: str, kind: str = "Real"):
    """FMPy's typed method of the instance's version: ``fmi(inst, "get")`` is getReal / getFloat64."""
    return getattr(inst.fmu, action + TYPE[_version(inst)][kind])


def references(inst: FmuInstance, name: str) -> list[int]:
    """The value references of a variable: FMI 3 the array's one, FMI 2 one per element (``name[i]``)."""
    if name in inst.vr:
        return [inst.vr[name]]
    count = sum(1 for n in inst.vr if n.startswith(f"{name}["))
    return [inst.vr[f"{name}[{i}]"] for i in range(1, count + 1)]


def size(inst: FmuInstance, name: str) -> int:
    """Number of values of a variable (FMI 3: the array's dimension; FMI 2: its element scalars)."""
    var = inst.variables.get(name)
    if var is not None and getattr(var, "dimensions", None):
        return int(var.dimensions[0].start)
    return len(references(inst, name))


def set_values(inst: FmuInstance, names: list[str], values: list[float]) -> None:
    fmi(inst, "set")([vr for n in names for vr in references(inst, n)], values)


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
    """The probe output, read with a raw typed get that must succeed."""
    status, value, errors = call(inst, fmi(inst, "get"), [inst.vr[PROBE_OUTPUT[name]]])
    assert status == OK and not errors, (status, errors)
    return value[0]


def step(inst: FmuInstance, t: float, h: float) -> tuple[int, object, list[str]]:
    return call(inst, inst.fmu.doStep, t, h)


def _set_thermal_inputs(inst: FmuInstance, ambient: float = 293.15, torques: np.ndarray | None = None) -> None:
    torques = np.full(size(inst, "nut_friction_curve.torque"), 0.3) if torques is None else torques
    set_values(inst, ["nut_friction_curve.torque", "ambient_temperature"], list(torques) + [ambient])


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
    """One element of the thermal FMU's friction curve input set to inf: the message names the element
    with its FMI 2 index, ``nut_friction_curve.torque[3]`` (in FMI 3 too)."""
    thermal = opened("BallScrewThermal")
    thermal.initialize()
    torques = np.full(size(thermal, "nut_friction_curve.torque"), 0.3)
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
    temperatures = np.full(size(mechanical, "nut.T"), 293.15)
    temperatures[2] = math.nan
    set_values(mechanical, ["nut.T"], list(temperatures))
    status, _, errors = step(mechanical, 0.0, 1.0)
    assert status in (DISCARD, ERROR) and any("nut.T[3] = nan" in e for e in errors), (status, errors)
    assert math.isnan(fmi(mechanical, "get")([mechanical.vr["displacement"]])[0])
    assert fmi(mechanical, "get", "Integer")([mechanical.vr["solver_status"]]) == [1]
    temperatures[2] = 293.15
    set_values(mechanical, ["nut.T"], list(temperatures))
    assert step(mechanical, 0.0, 1.0)[0] == OK  # the discarded step did not advance the FMU's time
    assert fmi(mechanical, "get", "Integer")([mechanical.vr["solver_status"]]) == [0]
    # source: displacement is 0 at the cold preloaded unloaded state (its definition, docs/fmu.md);
    # cold (the initial temperature everywhere) and unloaded here; 1e-9 m is the Newton force criterion's reach
    assert abs(fmi(mechanical, "get")([mechanical.vr["displacement"]])[0]) < 1e-9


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
    """A step starts where the last one ended (within the guard's relative tolerance); a step
    elsewhere is refused naming both times and the instance steps on."""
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



@pytest.mark.parametrize("name", NAMES)
def test_the_loader_reads_the_refusal_only_after_a_call_that_logged_an_error(opened, name, monkeypatch):
    """The native loader asks the slave for ``fmi_call_refused`` (a second call into Python) only
    after a call that logged an error: every refusal logs one in its own call (rules.refuse), so a
    call that logged none was not refused. Counted at the slave: valid gets, sets and steps make no
    refusal read; a step at the wrong time is still fmiError (it is refused, not discarded), read
    once; the next valid calls again none."""
    inst = opened(name)
    inst.initialize()
    version = _version(inst)
    method = "get_integer" if version == 2 else "get_int32"
    reads = []
    for slave in [o for o in gc.get_objects() if type(o).__name__ == name and hasattr(o, "_guarded_get") and hasattr(o, method)]:
        original = getattr(slave, method)

        def counted(vrs, _original=original):
            if list(vrs) == [0]:  # value reference 0: fmi_call_refused (rules.REFUSAL_VALUE_REFERENCE)
                reads.append(vrs)
            return _original(vrs)

        monkeypatch.setattr(slave, method, counted)   # pythonfmu(3) call the method by name on the object
    probe(inst, name)
    assert step(inst, 0.0, 1.0)[0] == OK and math.isfinite(probe(inst, name))
    if name == "BallScrewThermal":
        _set_thermal_inputs(inst)
    assert reads == [], "a valid call made the loader read the refusal variable"
    status, _, errors = step(inst, 5.0, 1.0)
    assert status == ERROR and any("currentCommunicationPoint = 5.0" in text for text in errors), (status, errors)
    assert len(reads) == 1
    assert step(inst, 1.0, 1.0)[0] == OK and math.isfinite(probe(inst, name))
    assert len(reads) == 1, "a valid call after a refusal made the loader read the refusal variable"

def test_bad_parameter_fails_initialisation_with_message(fmus):
    inst = FmuInstance(fmus["BallScrewMechanical"], "mechanical")
    try:
        inst.set_parameters({"mapping": "nearest"})
        with pytest.raises(SolverFailure, match="mapping = 'nearest'; allowed: interpolation"):
            inst.initialize()
    finally:
        inst.close()


def _bad_calls(inst: FmuInstance) -> list[tuple[str, object, list, list[str]]]:
    """(label, FMPy method, arguments, words the message must contain): an unknown value reference
    in a get and a set, a variable of each other type, a set of an output, and in FMI 3 a get and a
    set of an array with the wrong number of values (``nValues``)."""
    version = _version(inst)
    names, prefix = TYPE[version], f"fmi{version}"
    unknown = max(inst.vr.values()) + 1000
    real = inst.vr[PROBE_OUTPUT[inst.md.modelName]]
    integer = next(v for v in inst.variables.values() if v.type == names["Integer"])
    calls = [
        ("get unknown", fmi(inst, "get"), [[unknown]], [f"{prefix}Get{names['Real']}", str(unknown), "unknown"]),
        ("set unknown", fmi(inst, "set"), [[unknown], [1.5]], [f"{prefix}Set{names['Real']}", str(unknown), "unknown"]),
        *[(f"get{names[kind]} of {names['Real']}", fmi(inst, "get", kind), [[real]],
           [f"{prefix}Get{names[kind]}", str(real), names["Real"]]) for kind in ("Integer", "Boolean", "String")],
        (f"get{names['Real']} of {names['Integer']}", fmi(inst, "get"), [[integer.valueReference]],
         [f"{prefix}Get{names['Real']}", str(integer.valueReference), integer.name, names["Integer"]]),
        ("set an output", fmi(inst, "set"), [[real], [1.5]], [f"{prefix}Set{names['Real']}", str(real), "output"]),
    ]
    if version == 3:
        array = next(v for v in inst.variables.values() if v.type == "Float64" and v.causality == "input"
                     and v.dimensions)
        n = int(array.dimensions[0].start)
        calls += [("set an array short", inst.fmu.setFloat64, [[array.valueReference], [300.0] * 3],
                   ["fmi3SetFloat64", "nValues = 3", str(n)]),
                  ("get an array short", inst.fmu.getFloat64, [[array.valueReference], 3],
                   ["fmi3GetFloat64", "nValues = 3", str(n)])]
    return calls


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


def _slave(version: int, md, unzip: str, name: str):
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    return (FMU2Slave if version == 2 else FMU3Slave)(guid=md.guid, unzipDirectory=unzip, modelIdentifier=name,
                                                      instanceName="cycle")


@pytest.mark.parametrize("name", NAMES)
def test_500_instantiate_step_free_cycles(fmus, version, quick_scenario, name):
    from fmpy import extract, read_model_description

    path = fmus[name]
    md = read_model_description(str(path))
    unzip = extract(str(path))
    fmu = _slave(version, md, unzip, name)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    out = vr[PROBE_OUTPUT[name]]
    params = thermal_parameters_fmi(quick_scenario) if name == "BallScrewThermal" else {}
    get, set_ = getattr(fmu, f"get{TYPE[version]['Real']}"), getattr(fmu, f"set{TYPE[version]['Real']}")
    start = None
    try:
        for i in range(CYCLES + 20):
            if i == 20:
                start = rss_kib()
            fmu.instantiate() if version == 2 else fmu.instantiate(logMessage=lambda *args: None)
            if params:
                set_([vr["time_increment"]], [params["time_increment"]])
            if version == 2:
                fmu.setupExperiment(startTime=0.0)
                fmu.enterInitializationMode()
            else:
                fmu.enterInitializationMode(startTime=0.0)
            fmu.exitInitializationMode()
            if i % SOLVE_EVERY[name] == 0:
                fmu.doStep(0.0, 1.0)
                assert math.isfinite(get([out])[0])
            fmu.terminate()
            getattr(fmu, f"fmi{version}FreeInstance")(fmu.component)
        growth = rss_kib() - start
    finally:
        fmu.freeLibrary()
    assert growth < MEMORY_BOUND_KIB, f"RSS grew by {growth} KiB over {CYCLES} cycles"
