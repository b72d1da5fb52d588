"""The SSP package of an NUH scenario (scenarios/quick.yaml: one exchange of 300 s) run to its stop
time in the Jacobi hosts (OSP libcosim, FMPy's SSP runner) shows the warm mechanics.

Jacobi hosts step both FMUs and then transfer, so at the stop time the mechanics shows the
temperatures and nut position of one step before. With NUH's one exchange as the package's step that
was the cold state (the issue report); the package now steps at the thermal increment and ends one
increment after the duration (:func:`ballscrew_cosim.coupling.other_tools.package_experiment`), so the mechanics
at the stop time is NUH's warm state. (Stepping at the increment up to the duration only was tried:
one increment of lag is tens of mm of nut travel and 5 % of the warm displacement.)
"""
from __future__ import annotations

import math

import pytest
from ballscrew_cosim.fmi.ssp import (
    MECHANICAL,
    SENSORS,
    THERMAL,
    default_experiment,
    fmpy_parameter_set,
)
from ballscrew_cosim.coupling.other_tools import export_ssp

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

REL = 1e-6
"""Same FMUs, same increments: the thermal result of another host equals ours to round-off (the UH
package tests use the same tolerance)."""
COLD_FRACTION = 0.5
"""The stop-time mechanics must be nearer the warm than the cold state by this fraction of the change
(before: exactly the cold state); the REL check on it is the real one."""


@pytest.fixture(scope="module")
def nuh_package(built_fmus, quick_scenario, tmp_path_factory):
    assert quick_scenario.coupling.algorithm == "nuh"
    return export_ssp(quick_scenario, tmp_path_factory.mktemp("ssp_nuh") / "quick.ssp", fmus=built_fmus)


@pytest.fixture(scope="module")
def ours_nuh(built_fmus, quick_scenario):
    """Our master's NUH run of the quick scenario on the built FMUs."""
    from ballscrew_cosim.coupling.master import run_coupling
    from ballscrew_cosim.coupling.fmu_sides import make_fmu_sides

    thermal, mechanical, _ = make_fmu_sides(quick_scenario, next(iter(built_fmus.values())).parent)
    try:
        return run_coupling(quick_scenario, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()


def _assert_warm_at_the_stop_time(theirs: dict, ours) -> None:
    """``theirs``: the sensors at the duration (one row before the stop), the mechanics at the stop."""
    for name in SENSORS:  # source: our master's final thermal outputs; tolerance REL
        assert math.isclose(theirs["sensors_K"][name], ours.final_thermal_outputs[name], rel_tol=REL), name
    for key in ("displacement_m", "preload_force_N"):
        cold, warm = getattr(ours.friction_cold, key), getattr(ours.friction_warm, key)
        assert abs(theirs[key] - cold) > COLD_FRACTION * abs(warm - cold), (key, theirs[key], cold, warm)
        # source: our master's warm state (the final temperatures and position); tolerance REL, 1e-12 m about 0
        assert math.isclose(theirs[key], warm, rel_tol=REL, abs_tol=1e-12), (key, theirs[key], cold, warm)


def test_nuh_package_steps_at_the_thermal_increment_one_step_past_the_duration(nuh_package, quick_scenario):
    # source: quick.yaml, 300 s at a 1 s increment; exact (written with repr)
    assert default_experiment(nuh_package) == (301.0, quick_scenario.thermal.time_increment_s)


def test_libcosim_run_to_the_stop_time_shows_the_warm_mechanics(nuh_package, ours_nuh):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    stop_s, step_s = default_experiment(nuh_package)
    ex = CosimExecution.from_ssp_file(str(nuh_package))
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    index = {name: ex.slave_index_from_instance_name(name) for name in (THERMAL, MECHANICAL)}
    refs = {name: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for name, i in index.items()}
    n = round(stop_s / step_s)
    assert ex.step(n - 1)  # to the duration: the thermal outputs there
    sensors = observer.last_real_values(index[THERMAL], [refs[THERMAL][s] for s in SENSORS])
    assert ex.step(1)  # the last step, to the stop time and not beyond: the mechanics there
    displacement, preload = observer.last_real_values(index[MECHANICAL], [refs[MECHANICAL]["displacement"],
                                                                          refs[MECHANICAL]["preload_force"]])
    _assert_warm_at_the_stop_time({"sensors_K": dict(zip(SENSORS, sensors)), "displacement_m": displacement,
                                   "preload_force_N": preload}, ours_nuh)


def test_fmpy_simulate_ssp_to_the_stop_time_shows_the_warm_mechanics(nuh_package, ours_nuh):
    from fmpy.ssp.simulation import simulate_ssp

    stop_s, step_s = default_experiment(nuh_package)
    res = simulate_ssp(str(nuh_package), stop_time=stop_s, step_size=step_s,
                       parameter_set=fmpy_parameter_set(nuh_package))
    last = len(res) - 1  # row k: the connectors after the step from t_k (test_ssp_tools.py)
    assert last == round(stop_s / step_s) - 1  # the last step ends at the stop time: none beyond it
    _assert_warm_at_the_stop_time({"sensors_K": {s: res[f"thermal.{s}"][last - 1] for s in SENSORS},
                                   "displacement_m": res["mechanical.displacement"][last],
                                   "preload_force_N": res["mechanical.preload_force"][last]}, ours_nuh)
