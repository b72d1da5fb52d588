"""Shared test helpers, importable as ``helpers`` (pyproject: ``[tool.pytest.ini_options] pythonpath``).

- :mod:`helpers.calibration`: small calibrations on the lumped stand-in, with twin logs;
- :mod:`helpers.lumped_model`: :class:`~helpers.lumped_model.LumpedTestModel`, that stand-in;
- :mod:`helpers.golden`: the golden co-simulation cases and their comparison;
- :mod:`helpers.fake_models`: tiny models keeping the contract, for the master's plumbing;
- :mod:`helpers.thermal`: small FE meshes and the pendulum cycle of the thermal verification tests;
- :mod:`helpers.fmu`: loading an unpacked FMU with FMPy, logging every message;
- :mod:`helpers.module_seconds`: the order of the modules on the xdist workers, longest first.
"""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
"""The project folder."""
