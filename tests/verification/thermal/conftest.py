"""Shared fixtures of the thermal verification tests (their helpers: tests/helpers/thermal.py)."""
from __future__ import annotations

import pytest

from ballscrew_rig import default_rig_path, load_rig
from ballscrew_thermal import ThermalModel


@pytest.fixture(scope="session")
def rig():
    return load_rig(default_rig_path())


@pytest.fixture(scope="session")
def calibrated_model(rig):
    return ThermalModel(rig, rig.thermal_parameters.calibrated)
