"""The Python API: scenarios from a file or a mapping, changed by keyword, run with either backend.

``import ballscrew_cosim as bc`` gives (lazily, :mod:`ballscrew_cosim`): :func:`load_scenario`,
:func:`scenario_from_dict`, :meth:`Scenario.with_changes <ballscrew_cosim.scenario.Scenario.with_changes>`,
:func:`ballscrew_cosim.run.simulate` (``bc.simulate``) and its
:class:`~ballscrew_cosim.results.run_result.RunResult`. docs/python_api.md shows them at work.

Changes are validated exactly as the file is: the scenario's own keys (those its file or mapping
set) with the changes applied are validated again as one mapping, so a bad key or value raises the
:class:`~ballscrew_rig.UserInputError` that ``ballscrew validate`` prints for the same file.
"""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from ballscrew_rig import UserInputError
from ballscrew_rig.paths import shipped_rigs
from ballscrew_rig.safe_yaml import check_input_path
from ballscrew_rig.validation import model_in, validate_or_raise

from .scenario import Scenario, check_travel

__all__ = ["load_scenario", "scenario_from_dict", "with_changes"]

KEY_EXAMPLE = "dotted names of scenario keys, e.g. duration_s or operating_cycle.max_speed_rpm"


def load_scenario(path: Path | str) -> Scenario:
    """Read, validate and resolve a scenario file (:meth:`Scenario.from_file`).

    Raises
    ------
    UserInputError
        Any mistake, with the message ``ballscrew validate`` prints.
    """
    return Scenario.from_file(path)


def scenario_from_dict(data: dict[str, Any], base_dir: Path | str = ".") -> Scenario:
    """A scenario from the mapping a scenario file holds (what ``yaml.safe_load`` of the file gives).

    Parameters
    ----------
    data
        The keys of a scenario file; not modified.
    base_dir
        Folder that relative paths in ``data`` (``rig``, ``rig_overlay``,
        ``uncertainty.calibration_result``) resolve against, as a file's folder does.

    Raises
    ------
    UserInputError
        Any mistake, named ``scenario: key '...' has value ...; allowed: ...``.
    """
    if not isinstance(data, dict):
        raise UserInputError(f"scenario: the data is a {type(data).__name__}; allowed: a mapping of scenario keys "
                             "(what a scenario file holds)")
    scenario = validate_or_raise(Scenario, copy.deepcopy(data), "scenario")
    scenario._base_dir = Path(base_dir).resolve()
    _check_rig_and_travel(scenario, "scenario")
    return scenario


def with_changes(scenario: Scenario, changes: dict[str, Any]) -> Scenario:
    """``scenario`` with ``changes`` applied, validated as the file is; ``scenario`` is not changed.

    Parameters
    ----------
    scenario
        A validated scenario.
    changes
        Dotted scenario keys (the keys of sweep files, e.g. ``operating_cycle.max_speed_rpm``) and
        their new values. A mapping as the value sets the keys it names (``operating_cycle={
        "max_speed_rpm": 1000}`` is ``operating_cycle.max_speed_rpm=1000``); the other keys keep
        theirs. Any other value (a list too) replaces the value there.

    Raises
    ------
    UserInputError
        An unknown key or a bad value, with the message the CLI prints for the same mistake in the file.
    """
    raw = scenario.model_dump(mode="json", exclude_unset=True)
    where = scenario._where
    for key, value in changes.items():
        if not isinstance(key, str) or not key or any(not part for part in key.split(".")):
            raise UserInputError(f"{where}: change key {key!r}; allowed: {KEY_EXAMPLE}")
        _set(raw, key.split("."), value, Scenario)
    new = validate_or_raise(Scenario, raw, where)
    new._base_dir, new._where = scenario._base_dir, where
    if (new.rig, new.rig_overlay) == (scenario.rig, scenario.rig_overlay):
        new._rig = scenario._rig   # the same rig (a sweep's run may carry one that is no file)
    _check_rig_and_travel(new, where)
    return new


def _set(node: dict[str, Any], parts: list[str], value: Any, model: Any) -> None:
    """Set ``value`` at ``parts`` below ``node`` (mappings merged key by key); ``model`` (the pydantic
    class of ``node``, or None for a free mapping) maps an alias to its field so that the two names of
    one field (``coupling.algorithm``, ``coupling.method``) are never both set."""
    head, rest = parts[0], parts[1:]
    field = None
    fields = getattr(model, "model_fields", {}) if model is not None else {}
    for name, info in fields.items():
        names = [name, *(getattr(info.validation_alias, "choices", None) or [])]
        if head in names:
            field = info
            for other in names:
                if other != head:
                    node.pop(other, None)
            break
    sub_model = model_in(field.annotation) if field is not None else None
    if rest:
        if not isinstance(node.get(head), dict):
            node[head] = {}
        _set(node[head], rest, value, sub_model)
    elif isinstance(value, dict) and value and isinstance(node.get(head), dict):
        for key, item in value.items():
            _set(node[head], [str(key)], item, sub_model)
    else:
        node[head] = copy.deepcopy(value)


def _check_rig_and_travel(scenario: Scenario, where: str) -> None:
    """The checks :func:`ballscrew_cosim.scenario.load_scenario` makes after validation: the rig file
    exists, the nuts stay in its travel region."""
    if scenario._rig is None:
        try:
            check_input_path(scenario.rig_path, "rig", f"a shipped rig ({', '.join(shipped_rigs())}) or a rig YAML "
                                                       "file path relative to the scenario file")
        except UserInputError as exc:
            raise UserInputError(f"{where}: key 'rig' has value '{scenario.rig}', but {exc}") from None
    check_travel(scenario, scenario.rig_data, where)
