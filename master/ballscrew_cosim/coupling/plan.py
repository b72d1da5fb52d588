"""The master as plain objects (issue 10): a frozen plan built once from the scenario, and the
torque source the thermal side is fed from (the measured curve, or the mechanics' feedback).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ballscrew_rig import PendulumCycle


@dataclass(frozen=True)
class MeasuredCurve:
    """The nut friction torque from the rig's measured Stribeck table at each increment's |speed|;
    the mechanics' torque never goes back (the thermal side does not wait for the mechanics)."""

    table: Any
    feeds_back = False

    def torques(self, speeds_rad_s: np.ndarray, mechanical_torque_Nm: float) -> np.ndarray:
        return self.table.torque_Nm_at(speeds_rad_s)

    def to_thermal(self, last_increment_torque_Nm: float, mechanical_torque_Nm: float) -> float:
        return last_increment_torque_Nm


@dataclass(frozen=True)
class MechanicalFeedback:
    """The torque of the mechanical model (Steinert, Olaru) of the last exchange, held over the next
    interval (thesis §6.4)."""

    feeds_back = True

    def torques(self, speeds_rad_s: np.ndarray, mechanical_torque_Nm: float) -> np.ndarray:
        return np.full(len(speeds_rad_s), mechanical_torque_Nm)

    def to_thermal(self, last_increment_torque_Nm: float, mechanical_torque_Nm: float) -> float:
        return mechanical_torque_Nm


@dataclass(frozen=True)
class CouplingPlan:
    """What every coupling algorithm needs of a scenario, resolved once (SI units)."""

    duration_s: float
    increment_s: float
    ambient_K: float
    cycle: PendulumCycle
    loads_N: tuple[float, ...]
    friction_load_N: float
    mechanics_speed_rad_s: float
    torque_source: MeasuredCurve | MechanicalFeedback
    check_thermal: bool

    @classmethod
    def from_scenario(cls, scenario: Any) -> "CouplingPlan":
        lc = scenario.friction.load_case
        source = (MeasuredCurve(scenario.rig_data.stribeck_table) if scenario.friction.source == "stribeck_table"
                  else MechanicalFeedback())
        cycle = scenario.cycle()
        return cls(duration_s=float(scenario.duration_s), increment_s=float(scenario.thermal.time_increment_s),
                   ambient_K=scenario.ambient_K, cycle=cycle,
                   loads_N=tuple(float(f) for f in scenario.load_cases.axial_loads_N),
                   friction_load_N=0.0 if lc == "preload_only" else float(lc),
                   mechanics_speed_rad_s=cycle.peak_speed_rad_s, torque_source=source,
                   check_thermal=scenario.thermal.constant_temperatures_degC is None)

    def exchange_times(self, n: int) -> tuple[float, ...]:
        """``n`` equal exchange steps: ``t_k = duration * k / n``, k = 0..n (as :func:`~.protocol.time_grid`)."""
        return tuple(self.duration_s * k / n for k in range(n + 1))
