"""Run folders for the results tests: ``scenarios/quick.yaml`` run once per session through the CLI
(in-process backend, with plots so the report embeds the run's PNGs), and a changed run of it."""
from __future__ import annotations

from pathlib import Path

import pytest
from results_cli import CHANGED, run_quick


@pytest.fixture(scope="session")
def run_folder(tmp_path_factory) -> Path:
    """quick.yaml (plots on), run once."""
    return run_quick(tmp_path_factory.mktemp("runs"), "quick_ref", {})


@pytest.fixture(scope="session")
def changed_folder(tmp_path_factory) -> Path:
    """quick.yaml with :data:`CHANGED`: the same scenario name, other physics."""
    return run_quick(tmp_path_factory.mktemp("runs_changed"), "quick_changed", CHANGED)
