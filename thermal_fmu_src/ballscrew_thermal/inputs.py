"""Inputs of the thermal model and the checks of everything a user passes to it."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballscrew_rig import ThermalParameterSet, UserInputError


@dataclass(frozen=True)
class ThermalInputs:
    """Inputs of one step (docs/interfaces.md), held constant over the step.

    Parameters
    ----------
    spindle_speed_rad_s
        Signed spindle speed omega [rad/s].
    nut_position_m
        Test-nut centre in the spindle frame [m].
    nut_friction_torque_Nm
        Friction torque of the nut system M_rn (test nut + counter nut) [N m], >= 0.
    ambient_temperature_K
        Air and ground temperature T_inf [K].
    """

    spindle_speed_rad_s: float
    nut_position_m: float
    nut_friction_torque_Nm: float
    ambient_temperature_K: float

    def __post_init__(self) -> None:
        for name in ("spindle_speed_rad_s", "nut_position_m", "nut_friction_torque_Nm", "ambient_temperature_K"):
            v = getattr(self, name)
            if not isinstance(v, (int, float, np.floating)) or not math.isfinite(v):
                raise UserInputError(f"thermal input '{name}' = {v!r}; allowed: a finite number")
        if self.nut_friction_torque_Nm < 0:
            raise UserInputError(f"thermal input 'nut_friction_torque_Nm' = {self.nut_friction_torque_Nm!r}; "
                                 "allowed: >= 0")
        if not 200.0 <= self.ambient_temperature_K <= 400.0:
            raise UserInputError(f"thermal input 'ambient_temperature_K' = {self.ambient_temperature_K!r}; "
                                 "allowed: 200 K .. 400 K (kelvin, not degC)")


def unchecked_inputs(speed: float, position: float, torque: float, ambient: float) -> ThermalInputs:
    """ThermalInputs without re-validation (the caller validated whole input arrays at once)."""
    obj = object.__new__(ThermalInputs)
    object.__setattr__(obj, "spindle_speed_rad_s", speed)
    object.__setattr__(obj, "nut_position_m", position)
    object.__setattr__(obj, "nut_friction_torque_Nm", torque)
    object.__setattr__(obj, "ambient_temperature_K", ambient)
    return obj


def check_parameters(params) -> None:
    """A ThermalParameterSet with every value finite and > 0, else UserInputError."""
    if not isinstance(params, ThermalParameterSet):
        raise UserInputError(f"thermal parameters = {type(params).__name__}; allowed: a ThermalParameterSet "
                             "(rig.thermal_parameters.calibrated or .literature, or a model_copy of one)")
    for key, value in params.model_dump().items():
        if not (math.isfinite(value) and value > 0):
            raise UserInputError(f"thermal parameter '{key}' = {value!r}; allowed: a finite number > 0")


def check_settings(time_increment_s, initial_temperature_K, convection_update_interval_s, nut_path_samples) -> None:
    """The model settings of ``ThermalModel`` within their ranges, else UserInputError naming the key."""
    for key, value, low, high in (("time_increment_s", time_increment_s, 1e-6, 600.0),
                                  ("initial_temperature_K", initial_temperature_K, 200.0, 400.0),
                                  ("convection_update_interval_s", convection_update_interval_s, 1e-6, 3600.0)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and low <= value <= high):
            raise UserInputError(f"thermal model '{key}' = {value!r}; allowed: a number in [{low}, {high}]")
    if not (isinstance(nut_path_samples, int) and 1 <= nut_path_samples <= 100):
        raise UserInputError(f"thermal model 'nut_path_samples' = {nut_path_samples!r}; allowed: an integer 1..100")


def check_positions(position: np.ndarray, position_range: tuple[float, float]) -> None:
    """Every nut position [m] inside ``position_range`` (the travel region), else UserInputError."""
    lo, hi = position_range
    if position.min() < lo - 1e-9 or position.max() > hi + 1e-9:
        bad = position.min() if position.min() < lo - 1e-9 else position.max()
        raise UserInputError(f"thermal input 'nut_position_m' = {bad!r}; allowed: {lo:.6g} .. {hi:.6g} m "
                             "(every nut inside the spindle's travel region)")
