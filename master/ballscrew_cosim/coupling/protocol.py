"""The one small protocol through which the master talks to both models (thesis §6.4).

Two implementations keep it: :mod:`.inprocess` (the model objects directly) and :mod:`.fmu_sides`
(the two FMUs through FMPy); the master never knows which one it drives. Also here: how a run is cut
into exchange chunks and thermal increments (the thermal side follows the operating cycle itself;
the master feeds it the nut friction torque curve and the ambient temperature).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ballscrew_rig.cycle import split_increments
from ballscrew_rig.friction_curve import FrictionCurve
from ballscrew_rig.vocabulary import COUPLING_COMPONENTS, SENSOR_NAMES  # noqa: F401 - the protocol speaks this vocabulary

from ..fmi.calls import SolverFailure  # noqa: F401 - defined with the FMI calls, which raise it below the coupling

HEAT_FLOW_NAMES = ("fixed_bearing_heat_W", "loose_bearing_heat_W", "nut_screw_heat_W",
                   "convective_loss_W", "sink_loss_W")
ENERGY_NAMES = ("stored_energy_J", "heat_in_J", "heat_out_J", "energy_balance_rel")
THERMAL_OUTPUT_NAMES = SENSOR_NAMES + HEAT_FLOW_NAMES + ENERGY_NAMES
"""Scalar outputs of the thermal side, as in ``ThermalModel.outputs()`` (docs/interfaces.md)."""

BALL_QUANTITIES = ("normal_force_N", "contact_angle_rad", "max_pressure_Pa", "semi_axis_a_m",
                   "semi_axis_b_m", "axial_position_m")
"""Per-ball arrays of a mechanical result (``res.balls``)."""


@dataclass
class MechanicalResult:
    """What the master keeps of one mechanical solve (SI units).

    ``displacement_m`` is the test-nut centre relative to the screw thread next to it (no spindle
    wind-up), ``spindle_windup_m`` the wind-up (the nut relative to the spindle point under it minus
    ``displacement_m``), ``sensor_displacement_m`` what the rig's displacement sensor reads (zero at
    the cold unloaded state at the initial temperature); ``nut_friction_curve_Nm`` the nut friction torque at
    the rig's curve speeds for this contact state, ``nut_friction_torque_Nm`` that curve at the
    spindle speed input.
    """

    displacement_m: float
    preload_force_N: float
    nut_friction_torque_Nm: float
    iterations: int
    residual_N: float
    nut_friction_curve_Nm: np.ndarray
    sensor_displacement_m: float
    spindle_windup_m: float
    balls: dict[str, np.ndarray] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"displacement_m": self.displacement_m, "sensor_displacement_m": self.sensor_displacement_m,
                "spindle_windup_m": self.spindle_windup_m,
                "preload_force_N": self.preload_force_N, "nut_friction_torque_Nm": self.nut_friction_torque_Nm,
                "iterations": self.iterations, "residual_N": self.residual_N}


class ThermalSide(Protocol):
    """Thermal model as the master sees it."""

    def set_inputs(self, nut_friction_curve: FrictionCurve, ambient_temperature_K: float) -> None:
        """Nut friction torque curve over speed and ambient, held over the next :meth:`step` calls."""

    def step(self, time_s: float, step_s: float) -> None:
        """Advance along the operating cycle from cycle time ``time_s`` by ``step_s`` > 0 (increments of
        the thermal time increment from ``time_s``, the last one shorter where needed)."""

    def outputs(self) -> dict[str, float]:
        """Scalar outputs, keys :data:`THERMAL_OUTPUT_NAMES`."""

    def coupling_temperatures(self) -> dict[str, np.ndarray]:
        """Temperatures at the coupling nodes [K], keys :data:`COUPLING_COMPONENTS`."""

    def get_state(self) -> Any:
        """An opaque copy of the whole state."""

    def set_state(self, state: Any) -> None:
        """Restore a state from :meth:`get_state` (the state stays valid for another restore)."""

    def release_state(self, state: Any) -> None:
        """Free a state from :meth:`get_state` (FMU: ``fmi2FreeFMUstate``)."""

    def close(self) -> None:
        """Free resources."""


class MechanicalSide(Protocol):
    """Quasi-static mechanical model: outputs follow from the inputs (direct feedthrough)."""

    def set_inputs(self, temperatures: dict[str, np.ndarray], axial_load_N: float,
                   spindle_speed_rad_s: float, nut_position_m: float, sensor_holder_temperature_K: float) -> None:
        """Coupling temperatures [K], operating point and the displacement sensor holder's
        temperature [K] of the next solve."""

    def solve(self, balls: bool = True) -> MechanicalResult:
        """Equilibrium for the current inputs (``balls=False``: without the per-ball arrays)."""

    def get_state(self) -> Any:
        """An opaque copy of the inputs and the warm-start vectors the next solve starts from."""

    def set_state(self, state: Any) -> None:
        """Restore a state from :meth:`get_state`: the next solve is bit for bit the same."""

    def release_state(self, state: Any) -> None:
        """Free a state from :meth:`get_state`."""

    def close(self) -> None:
        """Free resources."""


def time_grid(duration_s: float, exchange_steps: int, increment_s: float) -> list[list[float]]:
    """Thermal step sizes of each exchange chunk.

    Chunk ``k`` spans ``[k, k + 1] * duration / exchange_steps``; it is cut into increments of
    ``increment_s`` and one shorter last increment where the chunk is not a multiple of it (a
    remainder below 1e-9 of the increment is merged into the previous one).
    """
    chunks: list[list[float]] = []
    for k in range(exchange_steps):
        a = duration_s * k / exchange_steps
        b = duration_s * (k + 1) / exchange_steps
        chunks.append(split_increments(b - a, increment_s))
    return chunks
