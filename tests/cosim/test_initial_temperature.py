"""The cold state on the real models (in-process): it is the
uniform initial temperature, counted once, and cold and warm load cases are one experiment.

Three one-minute variants of scenarios/quick.yaml:

- ``uniform``: ambient = initial = 25 degC and a spindle speed of 0.001 rpm (no heat to speak of:
  T1 rises by about 1e-6 K);
- ``constant``: the thermal model replaced by constant temperatures of 25 degC on every component,
  initial 25 degC, ambient 20 degC (the ambient must not enter the mechanics any more);
- ``at_20``: the same at 20 degC (= the rig's assembly temperature).

Tolerances: 1e-5 um on displacements and 1e-2 N on forces, the Newton force criterion of the
mechanical model (1e-3 N) over the contact stiffness, as in tests/cosim/test_golden.py.
"""
from __future__ import annotations

import pytest
from helpers import ROOT
from helpers.scenarios import run_inprocess as run
from helpers.scenarios import scenario_variant

from ballscrew_cosim.scenario import load_scenario

pytestmark = [pytest.mark.slow]

UM, N = 1e-5, 1e-2
ALL_25 = {"spindle": 25.0, "nut": 25.0, "counternut": 25.0}


def variant(**update):
    """quick.yaml cut to one minute, with ``update`` applied."""
    return scenario_variant(load_scenario(ROOT / "scenarios" / "quick.yaml"), duration_s=60.0, **update)


@pytest.fixture(scope="module")
def runs():
    return {
        # the load cases pinned to one nut position (the runs' cycles end in different places)
        "uniform": run(variant(ambient_degC=25.0, initial_temperature_degC=25.0, operating_cycle__max_speed_rpm=1e-3,
                               load_cases__nut_position_m=POSITION_M)),
        "constant": run(variant(ambient_degC=20.0, initial_temperature_degC=25.0,
                                thermal__constant_temperatures_degC=ALL_25, load_cases__nut_position_m=POSITION_M)),
        "at_20": run(variant(ambient_degC=20.0, initial_temperature_degC=20.0,
                             thermal__constant_temperatures_degC={k: 20.0 for k in ALL_25},
                             load_cases__nut_position_m=POSITION_M)),
    }


POSITION_M = 0.8
"""Test-nut centre of every load case of these runs [m] (inside the quick cycle's travel)."""


def _close(a, b):
    return (abs(a.displacement_m - b.displacement_m) * 1e6 <= UM
            and abs(a.sensor_displacement_m - b.sensor_displacement_m) * 1e6 <= UM
            and abs(a.preload_force_N - b.preload_force_N) <= N)


def test_uniform_start_without_heat_equals_constant_temperatures(runs):
    """A uniform start at 25 degC without heat = constant 25 degC temperatures, cold and warm, every
    load case (the initial temperature counted once: not 2 T_initial - T_ambient)."""
    assert abs(runs["uniform"].final_thermal_outputs["T1"] - (25.0 + 273.15)) < 1e-4  # no heat to speak of
    for u, c in zip(runs["uniform"].load_cases, runs["constant"].load_cases):
        assert _close(u.cold, c.cold) and _close(u.warm, c.warm)


def test_no_heat_warm_equals_cold(runs):
    """Cold and warm load cases at one nut position (item 2): without a temperature change they are
    the same solve."""
    for lc in runs["uniform"].load_cases + runs["constant"].load_cases:
        assert _close(lc.cold, lc.warm)


def test_uniform_25_equals_20_for_all_steel(runs):
    """Uniform temperature, all steel, radial expansion on: every part grows alike (no thermal load),
    so the preload is the one at 20 degC (the rig's assembly temperature) to the Newton tolerance.
    Under load the responses move only with the homogeneous scale of the whole drive, by at most the
    thermal strain alpha * dT = 11.6e-6 / K * 5 K = 5.8e-5 of their value (lengths, areas and Hertz
    radii all scale by 1 + alpha dT); the sensor reading likewise."""
    rig = variant().rig_data
    assert rig.assembly_temperature_degC == 20.0 and set(rig.materials) == {"steel"}
    strain = rig.materials["steel"].thermal_expansion_1_K * 5.0
    warm, cold = runs["constant"], runs["at_20"]
    assert abs(warm.friction_cold.preload_force_N - cold.friction_cold.preload_force_N) <= N
    assert abs(warm.friction_warm.preload_force_N - cold.friction_warm.preload_force_N) <= N
    for a, b in zip(warm.load_cases, cold.load_cases):
        for x, y in ((a.cold, b.cold), (a.warm, b.warm)):
            assert abs(x.displacement_m - y.displacement_m) <= strain * abs(y.displacement_m)
            assert abs(x.sensor_displacement_m - y.sensor_displacement_m) <= strain * abs(y.sensor_displacement_m)
            assert abs(x.preload_force_N - y.preload_force_N) <= strain * rig.preload.force_N
