"""Proof in other FMI tools: each FMU alone in FMPy, the UH coupling built through OSP libcosim's
API (the SSP package in other tools: test_ssp_tools.py)."""
from __future__ import annotations

import math

import numpy as np

from ballscrew_cosim.coupling.fmu_parameters import mechanical_parameters_fmi, thermal_parameters_fmi

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

REL = 1e-6


def test_thermal_fmu_alone_in_fmpy_simulate(built_fmus, quick_scenario, rig):
    """simulate_fmu with an input signal; the same constant inputs in-process give the same T1."""
    from fmpy import simulate_fmu

    from ballscrew_thermal import ThermalInputs, ThermalModel

    inputs = np.array([(0.0, 52.36, 0.8, 0.45, 293.15), (60.0, 52.36, 0.8, 0.45, 293.15)],
                      dtype=[("time", float), ("spindle_speed", float), ("nut_position", float),
                             ("nut_friction_torque", float), ("ambient_temperature", float)])
    res = simulate_fmu(str(built_fmus["BallScrewThermal"]), start_time=0.0, stop_time=60.0, output_interval=10.0,
                       input=inputs, output=["T1", "nut_screw_heat"],
                       start_values=dict(thermal_parameters_fmi(quick_scenario), internal_cycle=False))  # the inputs drive it
    model = ThermalModel(rig, quick_scenario.thermal_parameters(), time_increment_s=1.0,
                         initial_temperature_K=quick_scenario.initial_temperature_K)
    for _ in range(6):
        model.step(10.0, ThermalInputs(52.36, 0.8, 0.45, 293.15))
    assert res["T1"][-1] > 293.15 + 0.01  # the nut heats up
    assert math.isclose(res["T1"][-1], model.outputs()["T1"], rel_tol=1e-12)


def test_mechanical_fmu_alone_in_fmpy_simulate(built_fmus, quick_scenario, rig):
    from fmpy import simulate_fmu

    start = dict(mechanical_parameters_fmi(quick_scenario), axial_load=3000.0, nut_position=0.8)
    res = simulate_fmu(str(built_fmus["BallScrewMechanical"]), start_time=0.0, stop_time=2.0, output_interval=1.0,
                       start_values=start, output=["displacement", "preload_force", "ball[1].max_pressure"])
    from ballscrew_cosim.coupling.scenario_inputs import mechanical_options
    from ballscrew_cosim.coupling.sides import coupling_node_table_inprocess
    from ballscrew_mechanical import MechanicalModel, MechanicalOptions

    nodes = coupling_node_table_inprocess(rig)
    model = MechanicalModel(rig, MechanicalOptions(**mechanical_options(quick_scenario)), nodes)
    ref = model.solve({k: np.full(len(v), 293.15) for k, v in nodes.items()}, 3000.0, 0.0, 0.8,
                      initial_temperature_K=293.15)
    assert ref.displacement_m > 0
    assert math.isclose(res["displacement"][-1], ref.displacement_m, rel_tol=1e-9)
    assert math.isclose(res["preload_force"][-1], ref.preload_force_N, rel_tol=1e-9)


def test_uh_in_libcosim_agrees_with_our_master(built_fmus, uh5, ours_uh5):
    from ballscrew_cosim.coupling.other_tools import run_uh_libcosim

    theirs = run_uh_libcosim(uh5, built_fmus)
    for name, value in theirs["sensors_K"].items():
        assert math.isclose(value, ours_uh5.final_thermal_outputs[name], rel_tol=REL), name
    assert math.isclose(theirs["displacement_m"], ours_uh5.friction_warm.displacement_m, rel_tol=REL)
    assert math.isclose(theirs["preload_force_N"], ours_uh5.friction_warm.preload_force_N, rel_tol=REL)
    assert theirs["sensors_K"]["T1"] > 293.15 + 0.5  # it really ran: the test nut warmed up
