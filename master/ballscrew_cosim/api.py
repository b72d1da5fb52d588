"""The Python API: scenarios from a file or a mapping, changed by keyword, run with either backend.

``import ballscrew_cosim as bc`` gives (lazily, :mod:`ballscrew_cosim`): :func:`load_scenario`,
:func:`scenario_from_dict`, :meth:`Scenario.with_changes <ballscrew_cosim.scenario.Scenario.with_changes>`,
:func:`ballscrew_cosim.run.simulate` (``bc.simulate``) and its
:class:`~ballscrew_cosim.results.run_result.RunResult`. docs/python_api.md shows them at work.
"""
from __future__ import annotations

from pathlib import Path

from ballscrew_rig import UserInputError

from .scenario import Scenario, scenario_from_dict, with_changes

__all__ = ["UserInputError", "load_scenario", "scenario_from_dict", "with_changes"]


def load_scenario(path: Path | str) -> Scenario:
    """Read, validate and resolve a scenario file (:meth:`Scenario.from_file`: its errors name the file).

    Raises
    ------
    UserInputError
        Any mistake, with the message ``ballscrew validate`` prints.
    """
    return Scenario.from_file(path)
