"""Fixtures of the calibration tests (helpers in tests/helpers/calibration.py)."""
from pathlib import Path

import pytest
from helpers.calibration import write_small_calibration


@pytest.fixture()
def small_calibration(tmp_path) -> Path:
    return write_small_calibration(tmp_path)
