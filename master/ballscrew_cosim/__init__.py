"""Scenario files, operating cycle, co-simulation masters and the ``ballscrew`` command line.

The Python API (docs/python_api.md)::

    import ballscrew_cosim as bc

    scenario = bc.load_scenario("scenarios/quick.yaml").with_changes(duration_s=600)
    result = bc.simulate(scenario, backend="inprocess")
    result.load_cases            # a pandas DataFrame, units in the column names
    result.summary.sensors_degC  # the summary as typed fields
    result.to_folder("results/quick")

The names below are imported on first use (PEP 562): ``import ballscrew_cosim`` stays cheap and
loads no NumPy (the CLI limits the BLAS threads before NumPy loads).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .version import __version__

_EXPORTS = {
    "Scenario": "scenario",
    "load_scenario": "api",
    "scenario_from_dict": "api",
    "simulate": "run",
    "RunResult": "results.run_result",
    "RunSummary": "results.run_result",
    "UserInputError": "api",
    "SolverFailure": "run",
}
__all__ = ["RunResult", "RunSummary", "Scenario", "SolverFailure", "UserInputError", "__version__", "load_scenario",
           "scenario_from_dict", "simulate"]

if TYPE_CHECKING:
    from ballscrew_rig import UserInputError

    from .api import load_scenario, scenario_from_dict
    from .results.run_result import RunResult, RunSummary
    from .run import SolverFailure, simulate
    from .scenario import Scenario


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ballscrew_cosim' has no attribute '{name}'")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
