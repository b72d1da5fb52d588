"""Bad calls to the FMUs: an error status and a log message, never a dead host; no leak over
500 instantiate / step / free cycles."""
from __future__ import annotations

import math

import pytest
from helpers.fmu import CYCLES, MEMORY_BOUND_KIB, SOLVE_EVERY, rss_kib

from ballscrew_cosim.coupling.fmu_parameters import mechanical_parameters_fmi, thermal_parameters_fmi
from ballscrew_cosim.fmi.backend import FmuInstance
from ballscrew_cosim.coupling.protocol import SolverFailure


@pytest.fixture()
def thermal(built_fmus, quick_scenario):
    inst = FmuInstance(built_fmus["BallScrewThermal"], "thermal")
    inst.set_parameters(thermal_parameters_fmi(quick_scenario))
    yield inst
    inst.close()


@pytest.fixture()
def mechanical(built_fmus, quick_scenario):
    inst = FmuInstance(built_fmus["BallScrewMechanical"], "mechanical")
    inst.set_parameters(mechanical_parameters_fmi(quick_scenario))
    yield inst
    inst.close()


def _set_thermal_inputs(inst, speed=52.0, position=0.8, torque=0.4, ambient=293.15):
    inst.real_setter(["spindle_speed", "nut_position", "nut_friction_torque", "ambient_temperature"])(
        [speed, position, torque, ambient])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_thermal_non_finite_input_is_an_error_and_instance_survives(thermal, bad):
    thermal.initialize()
    _set_thermal_inputs(thermal, ambient=bad)  # internal-cycle mode (thermal_parameters_fmi): ambient is read
    with pytest.raises(SolverFailure, match="ambient_temperature.*allowed: a finite number"):
        thermal.do_step(0.0, 1.0)
    _set_thermal_inputs(thermal)
    thermal.do_step(0.0, 1.0)  # usable again
    assert math.isfinite(thermal.real_getter(["T1"])()[0])


@pytest.mark.parametrize("step", [0.0, -1.0, math.nan])
def test_zero_or_negative_step_is_an_error(thermal, mechanical, step):
    for inst in (thermal, mechanical):
        inst.initialize()
        with pytest.raises(SolverFailure, match="communication step size"):
            inst.do_step(0.0, step)


def test_step_before_initialisation_is_an_error(thermal, mechanical):
    for inst in (thermal, mechanical):
        with pytest.raises(SolverFailure, match="before a successful initialisation"):
            inst.do_step(0.0, 1.0)


def test_bad_parameter_fails_initialisation_with_message(built_fmus):
    inst = FmuInstance(built_fmus["BallScrewMechanical"], "mechanical")
    try:
        inst.set_parameters({"mapping": "nearest"})
        with pytest.raises(SolverFailure, match="mapping = 'nearest'; allowed: interpolation"):
            inst.initialize()
    finally:
        inst.close()


def test_mechanical_non_finite_temperature_is_an_error(mechanical):
    mechanical.initialize()
    setter = mechanical.real_setter(["nut.T[3]"])
    setter([math.nan])
    with pytest.raises(SolverFailure, match=r"nut.T\[3\] = nan"):
        mechanical.do_step(0.0, 1.0)
    assert math.isnan(mechanical.real_getter(["displacement"])()[0])
    assert mechanical.get_integer(["solver_status"]) == [1]
    setter([293.15])
    mechanical.do_step(0.0, 1.0)  # the discarded step did not advance the FMU's time
    assert mechanical.get_integer(["solver_status"]) == [0]
    assert abs(mechanical.real_getter(["displacement"])()[0]) < 1e-9  # cold, unloaded: zero




@pytest.mark.parametrize("name", ["BallScrewThermal", "BallScrewMechanical"])
def test_500_instantiate_step_free_cycles(built_fmus, quick_scenario, name):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = built_fmus[name]
    md = read_model_description(str(path))
    unzip = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=name, instanceName="cycle")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    out = vr["T1"] if name == "BallScrewThermal" else vr["displacement"]
    params = thermal_parameters_fmi(quick_scenario) if name == "BallScrewThermal" else {}
    start = None
    try:
        for i in range(CYCLES + 20):
            if i == 20:
                start = rss_kib()
            fmu.instantiate()
            if params:
                fmu.setReal([vr["time_increment"]], [params["time_increment"]])
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            if i % SOLVE_EVERY[name] == 0:
                fmu.doStep(0.0, 1.0)
                assert math.isfinite(fmu.getReal([out])[0])
            fmu.terminate()
            fmu.fmi2FreeInstance(fmu.component)
        growth = rss_kib() - start
    finally:
        fmu.freeLibrary()
    assert growth < MEMORY_BOUND_KIB, f"RSS grew by {growth} KiB over {CYCLES} cycles"
