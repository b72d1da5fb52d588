"""The rig's drive as typed data: preload, load-test apparatus, displacement sensor (thesis
§3.1-3.2), bearings, the measured Stribeck table and the Steinert and Olaru friction parameters
(§2.3.2, Tables 8 and 9).
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from .units import RAD_S_TO_RPM
from .validation import PosFloat, StrictModel


class Preload(StrictModel):
    force_N: float = PosFloat
    spacer_stiffness_N_m: float = PosFloat
    spacer_length_m: float = PosFloat


SensorMount = Literal["thread_at_test_nut", "support_nut"]
"""What the displacement sensor reads the test nut against: the screw thread next to the test nut
(the thesis' comparison quantity, §3.2 and §6.5) or a support nut on the same thread that carries
the sensor's holder (thesis §3.1, Fig. 19)."""


class LoadTestApparatus(StrictModel):
    """How the rig's load test applies its force (thesis §3.1: hydraulic actuators on a second ball
    screw, load sensors between actuator and test nut).

    ``force_offset_N``: force measured by the load sensor but not reaching the test nut's balls
    (guide friction of the test-nut table, a zero offset of the load sensor): the nut carries
    ``F - force_offset_N`` when the test reads ``F``.
    """

    force_offset_N: float = Field(default=0.0, ge=-1.0e5, le=1.0e5, allow_inf_nan=False)

    def nut_load_N(self, applied_load_N: float) -> float:
        """Axial load on the test nut's balls for a load-test reading ``applied_load_N`` [N]."""
        return float(applied_load_N) - self.force_offset_N


class DisplacementSensor(StrictModel):
    """The axial displacement sensor (LVDT) that reads the test nut (thesis §3.1-3.2).

    ``mount`` ``support_nut``: the holder is clamped at the support nut's centre and reaches the
    test nut's touch point; ``holder_length_m`` is the holder length between the clamp and the
    sensor tip (its thermal growth is in the reading), ``holder_material`` a key of ``materials``,
    ``touch_point_z_m`` the touch point in the test nut's own frame (origin at its centre).
    ``thread_at_test_nut``: the test nut relative to the thread next to it (holder values unused).
    """

    mount: SensorMount
    holder_length_m: float = PosFloat
    holder_material: str
    touch_point_z_m: float = Field(allow_inf_nan=False)



class FixedBearing(StrictModel):
    designation: str
    count: int = Field(gt=0)
    reference_torque_Nm: float = PosFloat


class LooseBearing(StrictModel):
    designation: str
    count: int = Field(gt=0)
    f0: float = PosFloat
    mean_diameter_mm: float = PosFloat
    grease_base_oil_viscosity_mm2_s: float = PosFloat


class Bearings(StrictModel):
    fixed: FixedBearing
    loose: LooseBearing


class StribeckTable(StrictModel):
    """The measured nut friction torque over spindle speed (thesis §6.4)."""

    speed_rpm: list[float]
    torque_Nm: list[float]

    def torque_Nm_at(self, spindle_speed_rad_s):
        """Nut friction torque [N m] at |speed| (a float or an array of speeds [rad/s]): linear in
        the table, held constant beyond its ends."""
        torque = np.interp(np.abs(spindle_speed_rad_s) * RAD_S_TO_RPM, self.speed_rpm, self.torque_Nm)
        return float(torque) if np.ndim(torque) == 0 else torque

    @model_validator(mode="after")
    def _monotonic(self) -> "StribeckTable":
        s = self.speed_rpm
        if len(s) < 2 or len(s) != len(self.torque_Nm):
            raise ValueError("allowed: at least two points and as many torques as speeds")
        if any(b <= a for a, b in zip(s, s[1:])) or s[0] < 0:
            raise ValueError("allowed: speeds >= 0 in strictly increasing order")
        if any(not (t > 0 and math.isfinite(t)) for t in self.torque_Nm):
            raise ValueError("allowed: positive finite torques")
        return self


class SteinertParameters(StrictModel):
    B: float = PosFloat
    C: float = PosFloat
    roughness_ball_um: float = PosFloat
    roughness_groove_um: float = PosFloat
    slide_friction: float = PosFloat
    slide_friction_adjusted: float = PosFloat
    coulomb_friction: float = PosFloat
    coulomb_friction_adjusted: float = PosFloat
    damping_constant: float = PosFloat


class OlaruParameters(StrictModel):
    B: float = PosFloat
    C: float = PosFloat
    roughness_ball_um: float = PosFloat
    roughness_groove_um: float = PosFloat
    mu_0: float = PosFloat
    mu_0_adjusted: float = PosFloat
    mu_min: float = PosFloat
    ball_friction: float = PosFloat
    slide_friction: float = PosFloat


class FrictionParameters(StrictModel):
    steinert: SteinertParameters
    olaru: OlaruParameters
