"""The native loader's direct Real gets and sets (``fmi/native/direct_calls.h``,
``native_calls.DirectRealCalls``), through FMPy's slaves of both FMI versions.

What could prove them wrong, and is checked here against the FMI library's own path (the slave's
``get_float64`` / ``get_real`` ... methods, which pythonfmu(3)'s C++ calls):

- a valid get or set must not reach the library's path, and must read and write exactly what it does
  (every Real output and input, bit for bit: both move IEEE doubles without arithmetic);
- a call the front end refuses must still be fmiError with its message, made by the library's path;
- a direct call that logged must pass its message on to the host in that same call;
- nothing may keep a view of the host's memory after the call (the loader releases its memoryviews).
"""
from __future__ import annotations

import gc

import numpy as np
import pytest
from ballscrew_cosim.coupling.fmu_parameters import (
    mechanical_parameters_fmi,
    thermal_parameters_fmi,
)
from ballscrew_cosim.fmi.backend import FmuInstance

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

OK, ERROR = 0, 3
NAMES = ("BallScrewThermal", "BallScrewMechanical")
LIBRARY_METHODS = {2: ("get_real", "set_real"), 3: ("get_float64", "set_float64")}
"""The slave methods of the FMI library's path for Real values, by FMI version."""


@pytest.fixture()
def opened(fmus, quick_scenario, version):
    """(instance initialised and stepped once, its slave object, calls of the library's Real path)."""
    made = []

    def open_(name: str):
        before = {id(o) for o in gc.get_objects() if type(o).__name__ == name}
        inst = FmuInstance(fmus[name], name)
        made.append(inst)
        slaves = [o for o in gc.get_objects() if type(o).__name__ == name and id(o) not in before]
        assert len(slaves) == 1, "one slave object per instantiation"
        slave = slaves[0]
        params = thermal_parameters_fmi if name == "BallScrewThermal" else mechanical_parameters_fmi
        inst.set_parameters(params(quick_scenario))
        inst.initialize()
        inst.do_step(0.0, 1.0)
        calls: list[str] = []
        for method in LIBRARY_METHODS[version]:
            original = getattr(slave, method)

            def counted(*args, _original=original, _method=method):
                calls.append(_method)
                return _original(*args)

            setattr(slave, method, counted)  # pythonfmu(3) call the method by name on the object
        return inst, slave, calls

    yield open_
    for inst in made:
        inst.close()


def _reals(inst: FmuInstance, causality: str) -> list[int]:
    """The value references of the Real (FMI 3: Float64) variables of one causality."""
    return [v.valueReference for v in inst.md.modelVariables
            if v.causality == causality and v.type in ("Real", "Float64")]


def _get(inst: FmuInstance, vrs: list[int]) -> np.ndarray:
    """A raw FMPy get of Real values (FMI 3: with nValues)."""
    if inst.md.fmiVersion.startswith("3"):
        return np.array(inst.fmu.getFloat64(vrs, _count(inst, vrs)))
    return np.array(inst.fmu.getReal(vrs))


def _count(inst: FmuInstance, vrs: list[int]) -> int:
    by_vr = {v.valueReference: v for v in inst.md.modelVariables}
    return sum(int(np.prod([int(d.start) for d in by_vr[vr].dimensions])) if by_vr[vr].dimensions else 1
               for vr in vrs)


@pytest.mark.parametrize("name", NAMES)
def test_valid_gets_and_sets_go_direct_and_equal_the_library_path_bit_for_bit(opened, name, version):
    inst, slave, calls = opened(name)
    get_name = LIBRARY_METHODS[version][0]
    outputs = _reals(inst, "output")
    direct = _get(inst, outputs)
    assert calls == [], f"a valid get went through the library's path: {calls}"
    library = np.array(getattr(type(slave), get_name)(slave, outputs))   # the path pythonfmu(3)'s C++ takes
    assert direct.shape == library.shape and direct.tobytes() == library.tobytes()

    inputs = _reals(inst, "input")
    current = np.array(getattr(type(slave), get_name)(slave, inputs))
    changed = current + np.linspace(0.25, 0.5, current.size)            # every input another value
    setter = inst.fmu.setFloat64 if version == 3 else inst.fmu.setReal
    setter(inputs, changed.tolist())
    assert calls == [], f"a valid set went through the library's path: {calls}"
    read_back = np.array(getattr(type(slave), get_name)(slave, inputs))
    assert read_back.tobytes() == changed.tobytes()


@pytest.mark.parametrize("name", NAMES)
def test_a_refused_real_set_is_still_an_error_made_by_the_library_path(opened, name, version):
    """Setting an output is refused by the front end (not by the loader's own checks): the direct
    set declines it, the library's path refuses it, fmiError with the message naming it."""
    from fmpy.fmi1 import FMICallException

    inst, _, calls = opened(name)
    output = _reals(inst, "output")[0]
    setter = inst.fmu.setFloat64 if version == 3 else inst.fmu.setReal
    before = len(inst.log.messages)
    with pytest.raises(FMICallException) as failed:
        setter([output], [1.0] * _count(inst, [output]))
    assert failed.value.status == ERROR
    assert calls == [LIBRARY_METHODS[version][1]]
    text = " ".join(t for s, t in inst.log.messages[before:] if s >= ERROR)
    assert f"value reference {output}" in text and "has causality output" in text, text  # rules._reference_error


@pytest.mark.parametrize("name", NAMES)
def test_a_direct_get_that_logged_passes_the_message_on_in_that_call(opened, name, version, monkeypatch):
    inst, slave, calls = opened(name)
    refresh = slave.adapter.refresh

    def refresh_and_log():
        slave._log_message("a message logged during a direct get", False)
        refresh()

    monkeypatch.setattr(slave.adapter, "refresh", refresh_and_log)
    inst.fmu.setDebugLogging(True, [])  # informational messages reach the host too (the loader's filter)
    before = len(inst.log.messages)
    values = _get(inst, _reals(inst, "output"))
    assert np.all(np.isfinite(values)) and calls == []
    assert "a message logged during a direct get" in [t for _, t in inst.log.messages[before:]]


@pytest.mark.parametrize("name", NAMES)
def test_no_view_of_the_callers_memory_outlives_a_direct_call(opened, name, version):
    """The loader releases its memoryviews after each call (a view still held would make the release
    fail); here the same calls with views over Python buffers, each released afterwards."""
    inst, slave, _ = opened(name)
    outputs = np.array(_reals(inst, "output"), dtype=np.uint32)
    values = bytearray(8 * _count(inst, outputs.tolist()))
    refs_view, values_view = memoryview(outputs.view(np.uint8)), memoryview(values)
    assert slave.direct_get_real(refs_view, values_view) == 1
    refs_view.release()
    values_view.release()   # BufferError if a NumPy array over it were still alive
    inputs = np.array(_reals(inst, "input"), dtype=np.uint32)
    current = np.array(getattr(type(slave), LIBRARY_METHODS[version][0])(slave, inputs.tolist()))
    refs_view, values_view = memoryview(inputs.view(np.uint8)), memoryview(current.view(np.uint8))
    assert slave.direct_set_real(refs_view, values_view) == 1
    refs_view.release()
    values_view.release()
    current[:] = np.nan   # the slave copied the values: changing the caller's array changes nothing
    again = np.array(getattr(type(slave), LIBRARY_METHODS[version][0])(slave, inputs.tolist()))
    assert np.all(np.isfinite(again))


@pytest.mark.parametrize("name", NAMES)
def test_instantiating_again_and_again_leaves_sys_path_as_it_was(fmus, name):
    """pythonfmu(3) insert the resources folder first on sys.path at every instantiation; the entry
    module's take_created_slave (called by the loader right after) drops the repeat, and the
    folders of instances unpacked into temporary folders once those are gone: ten more instances
    of each kind, the same sys.path (a leak would add twenty entries)."""
    import sys

    from ballscrew_cosim.fmi.backend import unpacked_dir

    kept = unpacked_dir(fmus[name])
    for unzip_dir in (kept, None, kept):   # the kept folder is added once; a removed one leaves at the next
        FmuInstance(fmus[name], name, unzip_dir).close()
    before = list(sys.path)
    for _ in range(10):
        FmuInstance(fmus[name], name).close()   # unpacked into a temporary folder, removed at close
        FmuInstance(fmus[name], name, kept).close()
    assert sys.path == before
