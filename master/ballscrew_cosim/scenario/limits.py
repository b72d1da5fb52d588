"""The bounds of a scenario's values: those the models would otherwise find only after they start
(validate runs every check run runs), and sizes that keep a run's outputs and wall time finite.
"""
from __future__ import annotations

import math

from ballscrew_rig.units import KELVIN_OFFSET_K

# The thermal model's bounds are written here, not imported (as THERMAL_MODEL_MAX_K and
# MIN_TIME_INCREMENT_S always were): importing any module of ballscrew_thermal loads the whole
# model and numba (its __init__), 1.3 s of the 1.9 s of `ballscrew validate`, which needs none of
# it. tests/unit/test_scenario_errors.py::test_scenario_bounds_are_the_thermal_models holds them
# equal to the model's own.
THERMAL_MODEL_MAX_K = 400.0
"""Highest initial temperature the thermal model accepts [K] (``ballscrew_thermal.inputs.check_settings``)."""
AIR_TABLE_MIN_K, AIR_TABLE_MAX_K = 230.0, 450.0
"""The range of the air property table of the convection correlations [K]
(``ballscrew_thermal.air.TABLE_T_MIN_K``, ``TABLE_T_MAX_K``)."""
MIN_TEMPERATURE_DEGC = float(math.ceil(AIR_TABLE_MIN_K - KELVIN_OFFSET_K))
"""Lowest ambient and initial temperature [degC]: the air property table of the convection
correlations starts at 230 K (-43.15 degC); with air and bodies above it every film temperature
(their mean) is inside the table. Rounded up to -43 degC: at exactly 230 K the film temperature
undershoots the table by rounding (-43.15 + 273.15 = 229.99999999999997)."""
MAX_INITIAL_TEMPERATURE_DEGC = round(min(AIR_TABLE_MAX_K, THERMAL_MODEL_MAX_K) - KELVIN_OFFSET_K, 9)
"""Highest initial body temperature [degC] (the thermal model's bound, inside the air table)."""
MIN_TIME_INCREMENT_S = 1e-6
"""Smallest thermal increment the thermal model accepts [s] (``ballscrew_thermal.inputs.check_settings``)."""
MAX_THERMAL_INCREMENTS = 10_000_000
"""Most thermal increments of a run: each is one implicit solve (about 0.3 ms for the shipped mesh,
so 1e7 are about an hour of wall time)."""
MAX_DURATION_S = 30 * 86400
"""Longest simulated time of a run, and longest dwell at a reversal [s] (30 days)."""
MAX_RECORDS = 1_000_000
"""Most rows of timeseries.csv (about 60 columns, 0.5 KB a row in memory: 500 MB)."""
MAX_GIF_FRAMES = 1000
"""Most frames of the temperature GIF (about 2.4 MB each while it is written)."""
MAX_LOAD_CASES = 1000
"""Most axial loads: each costs a cold and a warm static solve (100000 ran about 50 min)."""
MAX_LOAD_N = 1e6
"""Largest axial load in magnitude [N] (20 x the 50 kN the drive is rated for)."""
SCENARIO_NAME_ALLOWED = ("letters, digits, '_', '-' and '.', starting with a letter, digit or '_' (the name is the "
                         "folder results/<name>; '.' and '..' would write into another folder)")

