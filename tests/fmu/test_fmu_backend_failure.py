"""The master's FMU backend after a failed call: FMI 2.0 §2.1.3 allows only
fmi2FreeInstance (or fmi2Reset) after fmi2Error and no call at all after fmi2Fatal, so the backend
refuses every later call on that instance with one message, and a freed instance is never called
again (a call on a freed pythonfmu instance reads freed memory)."""
from __future__ import annotations

import pytest

from ballscrew_cosim.coupling.protocol import SolverFailure
from ballscrew_cosim.coupling.fmu_parameters import thermal_parameters_fmi
from ballscrew_cosim.fmi.backend import FmuInstance

pytestmark = [pytest.mark.slow, pytest.mark.fmu]


@pytest.fixture()
def thermal(built_fmus, quick_scenario):
    inst = FmuInstance(built_fmus["BallScrewThermal"], "thermal")
    inst.set_parameters(thermal_parameters_fmi(quick_scenario))
    inst.initialize()
    yield inst
    inst.close()


def test_after_an_error_every_call_is_refused_with_one_line(thermal):
    get = thermal.real_getter(["T1"])
    thermal.do_step(0.0, 1.0)
    with pytest.raises(SolverFailure) as first:  # the FMU is at t = 1: fmi2Error
        thermal.do_step(5.0, 1.0)
    assert "returned error" in str(first.value) and "currentCommunicationPoint = 5.0" in str(first.value)
    assert "\n" not in str(first.value)
    for call in (lambda: thermal.do_step(1.0, 1.0), get, thermal.get_state,
                 lambda: thermal.get_integer(["fmi_call_refused"])):
        with pytest.raises(SolverFailure, match="refused: the instance failed earlier") as later:
            call()
        assert "\n" not in str(later.value) and "currentCommunicationPoint = 5.0" in str(later.value)


def test_a_freed_instance_is_never_called(built_fmus, quick_scenario):
    inst = FmuInstance(built_fmus["BallScrewThermal"], "thermal")
    inst.initialize()
    get, put = inst.real_getter(["T1"]), inst.real_setter(["spindle_speed"])
    inst.close()
    for call in (get, lambda: put([1.0]), lambda: inst.do_step(0.0, 1.0), inst.get_state):
        with pytest.raises(SolverFailure, match="refused: the instance was freed"):
            call()
    inst.close()  # a second close does nothing


def test_after_fatal_neither_terminate_nor_free(built_fmus):
    """No FMU of ours returns fmi2Fatal (the loader reports a failed instance as fmi2Error), so the
    fatal status comes from a stand-in fmi2DoStep; the instance itself is real."""
    inst = FmuInstance(built_fmus["BallScrewMechanical"], "mechanical")
    inst.initialize()
    real_fmu = inst.fmu
    calls = []
    inst.calls.do_step = lambda time_s, step_s: 4  # the status fmi2DoStep would return
    real_fmu.terminate = lambda: calls.append("terminate")
    real_fmu.freeInstance = lambda: calls.append("free")
    with pytest.raises(SolverFailure, match="returned fatal"):
        inst.do_step(0.0, 1.0)
    with pytest.raises(SolverFailure, match="failed earlier"):
        inst.get_state()
    inst.close()
    assert calls == [] and inst.fmu is None
    del real_fmu.terminate, real_fmu.freeInstance  # the instance was fine: free it for real
    real_fmu.freeInstance()
