"""Sweep keys: dotted paths into the scenario schema (``operating_cycle.max_speed_rpm``) or, with
the prefix ``rig.``, into the base rig file (``rig.spindle.sections[1].outer_diameter_m``): parsed,
checked against the schema or the rig, and set in a scenario mapping (rig values:
:func:`ballscrew_rig.overlay.set_value`)."""
from __future__ import annotations

import copy
import difflib
from typing import Any

from ballscrew_rig import UserInputError
from ballscrew_rig.overlay import is_sourced, split_key
from ballscrew_rig.validation import model_in

from ..scenario import Scenario

RIG_PREFIX = "rig."
NOT_AXES = {"name": "the sweep names each run", "description": "not a simulation input",
            "rig": "rig values are swept through 'rig.<key>', e.g. rig.preload.force_N",
            "rig_overlay": "the base scenario's overlay is applied to every run's rig; rig values are swept "
                           "through 'rig.<key>'"}

def _split(key: str) -> list[str | int]:
    """``a.b[2].c`` -> ["a", "b", 2, "c"] (:func:`ballscrew_rig.overlay.split_key`, for scenario keys too)."""
    try:
        return split_key(key)
    except ValueError as exc:
        raise UserInputError(f"key '{key}': {exc}; allowed: dotted names with optional list indices, e.g. "
                             "operating_cycle.max_speed_rpm or rig.spindle.sections[1].z_end_m") from None


def _check_key(key: str, rig_raw: dict, where: str) -> None:
    """The key names a scenario field (through the schema) or a rig value (through the base rig)."""
    try:
        parts = _split(key)
    except UserInputError as exc:
        raise UserInputError(f"{where}: {exc}") from None
    if key.startswith(RIG_PREFIX):
        _check_rig_key(parts[1:], rig_raw, key, where)
        return
    if parts[0] in NOT_AXES:
        raise UserInputError(f"{where}: '{parts[0]}' cannot be swept ({NOT_AXES[parts[0]]}); allowed: other "
                             f"scenario keys ({', '.join(k for k in Scenario.model_fields if k not in NOT_AXES)}) "
                             "or rig.<key>")
    model: Any = Scenario
    for depth, part in enumerate(parts):
        if isinstance(part, int):
            continue
        if model is None:   # a free mapping (e.g. parameter_overrides): pydantic checks its keys
            return
        fields = model.model_fields
        if part not in fields:
            close = difflib.get_close_matches(str(part), list(fields), n=1, cutoff=0.6)
            hint = f" Did you mean '{'.'.join(map(str, parts[:depth] + [close[0]]))}'?" if close else ""
            raise UserInputError(f"{where}: unknown scenario key '{part}' in '{key}'.{hint} "
                                 f"allowed keys here: {', '.join(fields)}; rig values as rig.<key>")
        model = model_in(fields[part].annotation)
        nxt = parts[depth + 1] if depth < len(parts) - 1 else None
        if model is None and isinstance(nxt, str) and not _is_mapping(fields[part].annotation):
            raise UserInputError(f"{where}: '{'.'.join(map(str, parts[:depth + 1]))}' is a single value; "
                                 f"allowed: it as the whole key, not '{key}'")


def _check_rig_key(parts: list[str | int], rig_raw: dict, key: str, where: str) -> None:
    node: Any = rig_raw
    for depth, part in enumerate(parts):
        here = RIG_PREFIX + _join(parts[:depth])
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                n = len(node) if isinstance(node, list) else 0
                raise UserInputError(f"{where}: '{here}' has no item [{part}]; allowed: "
                                     + (f"an index 0..{n - 1}" if n else "no index (not a list)"))
            node = node[part]
            continue
        if is_sourced(node):
            raise UserInputError(f"{where}: '{here}' is a single value; allowed: it as the whole key, not '{key}'")
        if not isinstance(node, dict) or part not in node:
            allowed = list(node) if isinstance(node, dict) else []
            close = difflib.get_close_matches(str(part), allowed, n=1, cutoff=0.6)
            hint = f" Did you mean '{close[0]}'?" if close else ""
            raise UserInputError(f"{where}: the base rig has no key '{part}' in '{key}'.{hint} "
                                 f"allowed keys here: {', '.join(map(str, allowed)) or '(none: a list, use [i])'}")
        node = node[part]
    if isinstance(node, dict) and not is_sourced(node):
        raise UserInputError(f"{where}: '{key}' is a group of rig values; allowed: one of its values, e.g. "
                             f"{key}.{next(iter(node), '...')}")


def _set_path(data: dict, parts: list[str | int], value: Any) -> None:
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        if isinstance(part, int):
            node = node[part]
            continue
        if not isinstance(node.get(part), (dict, list)):
            node[part] = [] if isinstance(nxt, int) else {}
        node = node[part]
    node[parts[-1]] = copy.deepcopy(value)


def _is_mapping(annotation: Any) -> bool:
    if getattr(annotation, "__origin__", None) is dict:
        return True
    return any(_is_mapping(a) for a in getattr(annotation, "__args__", ()) or ())


def _join(parts: list[str | int]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (("." if out else "") + p)
    return out
