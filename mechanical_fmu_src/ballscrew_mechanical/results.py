"""Results of the mechanical model (SI units; thesis §2.3.1, §6.5): the per-ball contact state and one solve's outputs."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .balls import SCREW


@dataclass
class BallResults:
    """Per-ball arrays (balls ordered test nut first, then counter nut, each along +z).

    The contact characteristics have shape (n_balls, 2): column 0 (``SCREW``) is the ball-screw
    contact, column 1 (``NUT``) the ball-nut contact. Normal force and contact angle are the same for
    both contacts (ball equilibrium without inertia, Jones).
    """

    normal_force_N: np.ndarray
    contact_angle_rad: np.ndarray
    max_pressure_Pa: np.ndarray
    semi_axis_a_m: np.ndarray
    semi_axis_b_m: np.ndarray
    axial_position_m: np.ndarray   # (n,) ball centre z in the spindle frame
    angle_rad: np.ndarray          # (n,) helix angle theta of the ball
    nut_index: np.ndarray          # (n,) 0 test nut, 1 counter nut
    deformation_m: np.ndarray      # (n,) delta = |A| - A0 (negative: lost contact)
    ellipticity: np.ndarray        # (n, 2)

    @property
    def n(self) -> int:
        return len(self.axial_position_m)

    @property
    def in_contact(self) -> np.ndarray:
        return self.normal_force_N[:, SCREW] > 0


@dataclass
class MechanicalResult:
    """Result of :meth:`MechanicalModel.solve` (SI units)."""

    displacement_m: float
    preload_force_N: float
    nut_friction_torque_Nm: float
    sensor_displacement_m: float
    spindle_windup_m: float            # displacement of the test nut relative to the spindle under it minus
                                       # displacement_m: the thread's axial shift by the spindle's twist
    nut_friction_curve_Nm: np.ndarray  # (K,) at friction_curve_speeds_rad_s(rig)
    friction_components: dict
    balls: BallResults
    iterations: int
    residual_N: float
    axial_load_N: float
    nut_position_m: float
    spindle_speed_rad_s: float
    job: str
    load_steps: int
    element_temperatures_K: dict
    spindle_node_z_m: np.ndarray
    spindle_displacement_m: np.ndarray  # (n_nodes, 6)
    step_history: list = field(default_factory=list)  # (load_N, displacement_m, preload_N) per step


def ball_results(cfg, st, ch, lead_m: float) -> BallResults:
    """The per-ball results of the ball state ``st`` with contact characteristics ``ch``
    (:func:`.balls.contact_characteristics`) on configuration ``cfg``, thread lead ``lead_m`` [m]."""
    return BallResults(ch.normal_force_N, ch.contact_angle_rad, ch.max_pressure_Pa, ch.semi_axis_a_m,
                       ch.semi_axis_b_m, cfg.ball_z, 2 * np.pi * cfg.ball_z / lead_m, cfg.ball_nut_index,
                       st.deformation_m, ch.ellipticity)
