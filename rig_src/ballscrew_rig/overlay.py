"""Rig overlays: a small YAML file that replaces some values of a rig file without editing it."""
from __future__ import annotations

import copy
import difflib
import math
import re
from pathlib import Path
from typing import Any

import yaml

from .safe_yaml import UserInputError, load_yaml_mapping

OVERLAY_KEYS = ("overlay", "values")


def numeric_keys(raw: Any, path: str = "") -> dict[str, Any]:
    """Dotted key -> value of every ``{value, source}`` leaf of a raw rig mapping."""
    out: dict[str, Any] = {}
    if isinstance(raw, dict):
        if is_sourced(raw):
            out[path] = raw["value"]
            return out
        for key, val in raw.items():
            out.update(numeric_keys(val, f"{path}.{key}" if path else str(key)))
    return out


_KEY_PART = re.compile(r"^([^.\[\]]+)((?:\[\d+\])*)$")


def split_key(key: str) -> list[str | int]:
    """A dotted rig key as its parts: ``spindle.sections[1].z_end_m`` -> ``["spindle", "sections", 1, "z_end_m"]``.

    Raises
    ------
    ValueError
        A part that is not a name with optional list indices (the message names the part).
    """
    parts: list[str | int] = []
    for piece in key.split("."):
        m = _KEY_PART.match(piece)
        if not m:
            raise ValueError(f"part '{piece}' is not a name")
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return parts


def is_sourced(node: Any) -> bool:
    """A ``{value, source}`` leaf of a raw rig mapping."""
    return isinstance(node, dict) and set(node) == {"value", "source"}


def _node(data: Any, parts: list[str | int]) -> Any:
    """The node at ``parts`` (names into mappings, indices into lists)."""
    for part in parts:
        if (isinstance(part, int) and isinstance(data, list)) or (isinstance(part, str) and isinstance(data, dict)):
            data = data[part]
        else:
            raise KeyError(part)
    return data


def get_value(rig: dict, key: str) -> Any:
    """The value at a dotted key of a rig mapping, raw (a ``{value, source}`` leaf gives its value)
    or plain (sources stripped).

    Raises
    ------
    KeyError, IndexError
        The rig has no such key.
    """
    node = _node(rig, split_key(key))
    return node["value"] if is_sourced(node) else node


def set_value(rig: dict, key: str, value: Any, source: str | None = None) -> None:
    """Set the value at a dotted key of a rig mapping in place: a ``{value, source}`` leaf gets
    ``value`` and ``source`` (kept if None), a plain leaf ``value``.

    Raises
    ------
    KeyError, IndexError
        The mapping above the leaf does not exist.
    """
    *path, last = split_key(key)
    parent = _node(rig, path)
    leaf = parent[last] if isinstance(last, int) or last in parent else None
    if is_sourced(leaf):
        leaf["value"] = copy.deepcopy(value)
        if source is not None:
            leaf["source"] = source
    else:
        parent[last] = copy.deepcopy(value)


def read_overlay(path: Path | str) -> dict[str, dict]:
    """Read an overlay file: dotted key -> ``{value, source}``.

    Raises
    ------
    UserInputError
        Unknown top-level keys, a value without a source, a non-number.

    Notes
    -----
    An overlay (written by ``ballscrew calibrate`` with a ``stage: mechanical`` file, or by hand) is::

        overlay:                       # descriptive, no sources needed
          rig: wzl_test_rig            # the rig it was made for (informational)
          data: load_test.csv          # the measured data the values come from
          date: 2026-12-15
          calibration: calibration_mechanical.yaml
        values:                        # dotted rig keys, each {value, source}
          preload.force_N: {value: 2710.5, source: "calibrated: load_test.csv, 2026-12-15, 1 sigma 35.2"}
          nuts.test_nut.contact_angle_deg: {value: 44.1, source: "calibrated: ..."}

    :func:`apply_overlay` replaces those leaves in the raw rig mapping (before the sources are
    stripped, so :attr:`Rig.sources` names the overlay's source); every key must already exist in the
    rig file and hold a number (a typo gets one message with the closest key). ``load_rig(path,
    overlay=FILE)`` is the entry point.
    """
    path = Path(path)
    raw = load_yaml_mapping(path, "rig overlay")
    extra = sorted(set(raw) - set(OVERLAY_KEYS))
    if extra:
        raise UserInputError(f"rig overlay '{path}': unknown key(s) {extra}; allowed: {', '.join(OVERLAY_KEYS)}")
    values = raw.get("values")
    if not isinstance(values, dict) or not values:
        raise UserInputError(f"rig overlay '{path}': key 'values' is {values!r}; allowed: a mapping of dotted rig "
                             "keys to {value, source}")
    for key, leaf in values.items():
        if not (isinstance(leaf, dict) and set(leaf) == {"value", "source"}):
            raise UserInputError(f"rig overlay '{path}': key 'values.{key}' is {leaf!r}; allowed: {{value: <number>, "
                                 "source: '...'}")
        v, src = leaf["value"], leaf["source"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise UserInputError(f"rig overlay '{path}': key 'values.{key}.value' is {v!r}; allowed: a finite number")
        if not isinstance(src, str) or not src.strip():
            raise UserInputError(f"rig overlay '{path}': key 'values.{key}.source' is {src!r}; allowed: a non-empty "
                                 "string")
    return dict(values)


def apply_overlay(raw_rig: dict, overlay: Path | str | dict[str, dict], where: str = "rig overlay") -> dict:
    """A copy of the raw rig mapping with the overlay's leaves replaced.

    Parameters
    ----------
    raw_rig
        The rig file as read (``{value, source}`` leaves).
    overlay
        An overlay file, or an already read mapping dotted key -> ``{value, source}``.

    Raises
    ------
    UserInputError
        A key that is not a numeric key of the rig (with the closest one), or a type change
        (integer key given a fraction).
    """
    if not isinstance(overlay, dict):
        where = f"rig overlay '{overlay}'"
        overlay = read_overlay(overlay)
    out = copy.deepcopy(raw_rig)
    known = numeric_keys(out)
    for key, leaf in overlay.items():
        if key not in known:
            close = difflib.get_close_matches(key, list(known), n=1, cutoff=0.6)
            hint = f" Did you mean '{close[0]}'?" if close else ""
            raise UserInputError(f"{where}: key '{key}' is not a number of the rig file.{hint} allowed: a dotted key "
                                 "of a {value, source} entry, e.g. preload.force_N")
        old = known[key]
        if isinstance(old, str):
            try:
                old = float(old)          # YAML 1.1 reads 1.0e10 as text; pydantic reads it as a number
            except ValueError:
                pass
        if isinstance(old, bool) or not isinstance(old, (int, float)):
            raise UserInputError(f"{where}: key '{key}' holds {old!r} in the rig file; allowed: keys of single numbers")
        new = leaf["value"]
        if isinstance(old, int) and float(new) != int(new):
            raise UserInputError(f"{where}: key '{key}' = {new!r}, but the rig value {old!r} is an integer; "
                                 "allowed: an integer")
        set_value(out, key, int(new) if isinstance(old, int) else float(new), str(leaf["source"]))
    return out


def write_overlay(path: Path | str, values: dict[str, dict], meta: dict[str, Any], header: str = "") -> Path:
    """Write an overlay file (``values``: dotted key -> ``{value, source}``; ``meta``: the
    descriptive ``overlay`` block)."""
    path = Path(path)
    doc = {"overlay": {k: str(v) for k, v in meta.items()},
           "values": {k: {"value": float(v["value"]), "source": str(v["source"])} for k, v in values.items()}}
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=200)
    comment = "".join(f"# {line}\n" for line in header.splitlines()) if header else ""
    path.write_text(comment + text, encoding="utf-8")
    return path


def write_rig_with_overlay(rig_path: Path | str, overlay: Path | str, out_path: Path | str) -> Path:
    """Write a complete rig file = the rig with the overlay applied (for consumers that take a rig
    file, e.g. the FMUs' embedded rig); the overlay's sources are kept on its values."""
    raw = apply_overlay(load_yaml_mapping(Path(rig_path), "rig"), overlay)
    out = Path(out_path)
    out.write_text(f"# {Path(rig_path).name} with the rig overlay {Path(overlay).name} applied\n"
                   + yaml.safe_dump(raw, sort_keys=False, width=200), encoding="utf-8")
    return out
