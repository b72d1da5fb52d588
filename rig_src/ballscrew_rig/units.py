"""Unit conversions at the edges (scenario keys, plots, reports). SI inside; each defined once here."""
from __future__ import annotations

import math

KELVIN_OFFSET_K = 273.15
"""T [K] = T [degC] + KELVIN_OFFSET_K."""
RPM_TO_RAD_S = 2.0 * math.pi / 60.0
"""omega [rad/s] = n [rpm] * RPM_TO_RAD_S."""
RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)
"""n [rpm] = omega [rad/s] * RAD_S_TO_RPM."""


def degC_to_K(value_degC: float) -> float:
    """Celsius temperature to kelvin."""
    return value_degC + KELVIN_OFFSET_K


def K_to_degC(value_K: float) -> float:
    """Kelvin to Celsius temperature (works on arrays too)."""
    return value_K - KELVIN_OFFSET_K
