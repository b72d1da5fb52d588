"""The master as plain objects: a frozen plan built once from the scenario.

The thermal side is fed a nut friction torque curve over speed: before the first exchange
the cold mechanical state's curve, after every exchange the curve of that exchange's state. With the
measured Stribeck table unscaled (``friction.source: stribeck_table``, ``friction.scaling: none``)
that curve is the measured table whatever the state, so nothing feeds back (:attr:`CouplingPlan.feeds_back`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ballscrew_rig import PendulumCycle
from ballscrew_rig.friction_curve import FrictionCurve, friction_curve_speeds_rad_s


@dataclass(frozen=True)
class CouplingPlan:
    """What every coupling algorithm needs of a scenario, resolved once (SI units)."""

    duration_s: float
    increment_s: float
    ambient_K: float
    initial_K: float
    cycle: PendulumCycle
    loads_N: tuple[float, ...]
    """The load test's loads as its load sensor reads them (``load_cases.axial_loads_N``)."""
    nut_loads_N: tuple[float, ...]
    """What of them reaches the test nut's balls (rig ``load_test.force_offset_N``)."""
    friction_load_N: float
    cold_load_case_position_m: float
    warm_load_case_position_m: float
    """Test-nut centre of the cold and the warm load cases (``Scenario.load_case_nut_positions_m``)."""
    mechanics_speed_rad_s: float
    curve_speeds_rad_s: np.ndarray
    """The K speeds of the exchanged friction curve (:func:`ballscrew_rig.friction_curve.friction_curve_speeds_rad_s`)."""
    feeds_back: bool
    """False with the unscaled measured table: the curve never depends on the contact state."""
    check_thermal: bool

    @classmethod
    def from_scenario(cls, scenario: Any) -> "CouplingPlan":
        lc = scenario.friction.load_case
        cycle = scenario.cycle()
        feeds_back = scenario.friction.source != "stribeck_table" or scenario.friction.scaling != "none"
        loads = tuple(float(f) for f in scenario.load_cases.axial_loads_N)
        cold_z, warm_z = scenario.load_case_nut_positions_m
        return cls(duration_s=float(scenario.duration_s), increment_s=float(scenario.thermal.time_increment_s),
                   ambient_K=scenario.ambient_K, initial_K=scenario.initial_temperature_K, cycle=cycle,
                   loads_N=loads, nut_loads_N=tuple(scenario.rig_data.load_test.nut_load_N(f) for f in loads),
                   friction_load_N=0.0 if lc == "preload_only" else float(lc),
                   cold_load_case_position_m=cold_z, warm_load_case_position_m=warm_z,
                   mechanics_speed_rad_s=cycle.peak_speed_rad_s,
                   curve_speeds_rad_s=friction_curve_speeds_rad_s(scenario.rig_data),
                   feeds_back=feeds_back, check_thermal=scenario.thermal.constant_temperatures_degC is None)

    def exchange_times(self, n: int) -> tuple[float, ...]:
        """``n`` equal exchange steps: ``t_k = duration * k / n``, k = 0..n (as :func:`~.protocol.time_grid`)."""
        return tuple(self.duration_s * k / n for k in range(n + 1))

    def curve(self, torques_Nm: np.ndarray) -> FrictionCurve:
        """The friction curve of a mechanical result's ``nut_friction_curve_Nm`` (at :attr:`curve_speeds_rad_s`)."""
        torques = np.asarray(torques_Nm, dtype=float)
        if torques.shape != self.curve_speeds_rad_s.shape:
            raise ValueError(f"nut friction curve of {torques.shape} torques; the rig's curve has "
                             f"{self.curve_speeds_rad_s.size} speeds")
        return FrictionCurve(self.curve_speeds_rad_s, torques.copy())
