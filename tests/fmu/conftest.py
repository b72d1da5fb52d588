"""Fixtures of the FMU tests that run once per FMI version."""
from __future__ import annotations

import pytest
from ballscrew_rig.vocabulary import FMI_VERSIONS
from helpers.fmu import fmus_of_version


@pytest.fixture(scope="module", params=FMI_VERSIONS)
def version(request) -> int:
    """The FMI version a module's tests run with: each module runs once per version."""
    return request.param


@pytest.fixture(scope="module")
def fmus(version) -> dict:
    """The two FMUs of that version (built once, rebuilt only when stale)."""
    return fmus_of_version(version)
