"""Regression: summaries of scenarios/quick.yaml in NUH and UH, and in UH with friction feedback on the
real models (scaled measured curve, Steinert), against golden files; two runs of the same
scenario give the same numbers. Each feedback golden is paired with an independent check: the
master's UH equals the UH loop of thesis §6.4.3 written out here on the model objects (thermal
``simulate`` per interval fed the curve of the last mechanical solve), and without feedback UH
equals NUH exactly.

Tolerance: 1e-6 relative (plus 1e-9 absolute for values near zero): far above the run-to-run
noise (none: runs are deterministic), far below any physical change worth noticing. Mechanical
results are converged only to the Newton force criterion (1e-3 N, MechanicalOptions
.force_tolerance_N), so a different but equally valid start vector moves them by up to that much:
forces (keys ending in _N) get 1e-2 N absolute, displacements (_um) 1e-5 um (a force of 1e-2 N over
the ~1e9 N/m contact stiffness is 1e-5 um). Regenerate
with ``python -m helpers.golden`` from tests/ (see tests/helpers/golden.py).
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from helpers.golden import CASES, GOLDEN, compare, run_case, scenario

from ballscrew_rig.friction_curve import FrictionCurve, friction_curve_speeds_rad_s
from ballscrew_rig.units import KELVIN_OFFSET_K

pytestmark = [pytest.mark.slow, pytest.mark.fmu]


@pytest.fixture(scope="module")
def runs(built_fmus, tmp_path_factory):
    return {case: run_case(case, tmp_path_factory.mktemp(case)) for case in CASES}


@pytest.mark.parametrize("case", list(CASES))
def test_matches_golden_summary(runs, case):
    expected = json.loads((GOLDEN / f"quick_{case}.json").read_text())
    problems = compare(runs[case], expected)
    assert not problems, "\n".join(problems[:20])


def explicit_uh_by_hand(case: str, exchanges: int) -> dict:
    """UH (thesis §6.4.3) on the in-process models without the master: the cold state's curve over
    the first interval, then per interval one ``ThermalModel.simulate`` along the cycle and one
    mechanical solve at the interval's end (nut where the cycle has it, sensor holder at the mean of
    T3 and T4) whose ``nut_friction_curve_Nm`` is fed over the next. Returns the final sensors [K],
    the last solve and the exchanged curves."""
    from ballscrew_mechanical import MechanicalModel, MechanicalOptions
    from ballscrew_thermal import ThermalModel, coupling_node_table

    sc = scenario(case)
    rig, cycle = sc.rig_data, sc.cycle()
    f = sc.friction
    options = MechanicalOptions(mapping=sc.mapping.method, minimum_nodes=sc.mapping.minimum_nodes,
                                friction_model=f.source, friction_parameters=f.parameters, friction_scaling=f.scaling,
                                load_job=sc.mechanics.load_job, load_steps=sc.mechanics.load_steps)
    nodes = {k: np.asarray(v, float) for k, v in coupling_node_table(rig).items()}
    mech = MechanicalModel(rig, options, nodes)
    thermal = ThermalModel(rig, sc.thermal_parameters(), time_increment_s=sc.thermal.time_increment_s,
                           initial_temperature_K=sc.initial_temperature_K)
    T0, speed = sc.initial_temperature_K, cycle.peak_speed_rad_s
    temps = {k: np.full(len(v), T0) for k, v in nodes.items()}
    res = mech.solve(temps, 0.0, speed, cycle.nut_position(0.0), initial_temperature_K=T0, sensor_holder_temperature_K=T0)
    speeds = friction_curve_speeds_rad_s(rig)
    curves = [np.asarray(res.nut_friction_curve_Nm, float)]
    times = [sc.duration_s * k / exchanges for k in range(exchanges + 1)]
    for t0, t1 in zip(times, times[1:]):
        thermal.simulate(cycle, t1 - t0, nut_friction_torque_Nm=FrictionCurve(speeds, curves[-1]),
                         ambient_temperature_K=sc.ambient_K, record_every_s=t1 - t0, cycle_time_offset_s=t0)
        out = thermal.outputs()
        res = mech.solve(thermal.coupling_temperatures(), 0.0, speed, cycle.nut_position(t1), initial_temperature_K=T0,
                         sensor_holder_temperature_K=0.5 * (out["T3"] + out["T4"]))
        curves.append(np.asarray(res.nut_friction_curve_Nm, float))
    return {"sensors_K": thermal.outputs(), "last": res, "curves": curves}


@pytest.mark.parametrize("case", ["uh_scaled", "uh_steinert"])
def test_feedback_uh_is_the_explicit_loop_on_the_models(runs, case):
    """The master's UH with feedback (FMU backend) = the loop written out on the model objects:
    every sensor to 1e-9 relative (FMU == in-process, docs/interfaces.md), the last solve's torque to
    1e-6 relative (the Newton force criterion, 1e-3 N of the 2500 N preload). The curve must actually move
    (its largest change over the run above 1e-4 N m), so the feedback is exercised."""
    ref = explicit_uh_by_hand(case, 5)
    ours = runs[case]
    for name, value_degC in ours["sensors_degC"].items():
        assert abs(value_degC + KELVIN_OFFSET_K - ref["sensors_K"][name]) <= 1e-9 * ref["sensors_K"][name], name
    warm = ours["nut_friction_torque_Nm"]["mechanical_warm"]  # the last solve's torque at the peak speed
    assert abs(warm - ref["last"].nut_friction_torque_Nm) <= 1e-6 * warm  # 1e-3 N of 2500 N preload: 4e-7
    assert np.max(np.abs(ref["curves"][-1] - ref["curves"][0])) > 1e-4


@pytest.mark.parametrize("case", ["uh_scaled", "uh_steinert"])
def test_feedback_heats_as_the_torque_says(runs, case):
    """With feedback UH differs from NUH (which holds the cold curve all along) in the direction of
    the exchanged torque: if the curves handed back over the intervals lie above the cold one on
    average at the cycle's peak speed (where the nut spends most of a stroke), UH puts in more heat
    and ends warmer (T1), else cooler; by more than 1e-4 K (measured: 0.034 K scaled, 4.5e-4 K Steinert)."""
    sc = scenario(case)
    peak = sc.cycle().peak_speed_rad_s
    speeds = friction_curve_speeds_rad_s(sc.rig_data)
    nuh = explicit_uh_by_hand(case, 1)
    ref = explicit_uh_by_hand(case, 5)
    excess = np.mean([np.interp(peak, speeds, c) - np.interp(peak, speeds, ref["curves"][0]) for c in ref["curves"][1:-1]])
    warmer = runs[case]["sensors_degC"]["T1"] + KELVIN_OFFSET_K - nuh["sensors_K"]["T1"]
    assert abs(warmer) > 1e-4 and np.sign(warmer) == np.sign(excess), (warmer, excess)


def test_without_feedback_uh_equals_nuh_exactly(runs):
    """Unscaled measured curve: the thermal side gets the measured table in every interval, so UH
    and NUH heat alike: the sensors are identical (==, the thermal side is stepped in the same chunks:
    the exchanges at 60 s fall on the 5 s records); the load cases agree to the golden tolerance
    (the mechanics warm-starts from different earlier solves)."""
    assert runs["uh"]["sensors_degC"] == runs["nuh"]["sensors_degC"]
    problems = compare({"load_cases": runs["uh"]["load_cases"]}, {"load_cases": runs["nuh"]["load_cases"]})
    assert not problems, problems


def test_warm_differs_from_cold_and_uh_has_its_exchanges(runs):
    for case, summary in runs.items():
        assert summary["exchange_steps"] == (1 if case == "nuh" else 5)
        for lc in summary["load_cases"]:
            assert lc["displacement_warm_um"] != lc["displacement_cold_um"]
        assert abs(summary["energy_balance_error"]) < 1e-6


def test_two_runs_give_the_same_numbers(runs, tmp_path):
    again = run_case("nuh", tmp_path)
    assert again == runs["nuh"]
