"""Dotted scenario keys (``operating_cycle.max_speed_rpm``) set in the mapping of a scenario file,
for :meth:`Scenario.with_changes` and the sweep axes."""
from __future__ import annotations

import copy
from typing import Any

from ballscrew_rig.validation import model_in

KEY_EXAMPLE = "dotted names of scenario keys, e.g. duration_s or operating_cycle.max_speed_rpm"


def set_key(node: dict[str, Any], parts: list[str], value: Any, model: Any) -> None:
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
        set_key(node[head], rest, value, sub_model)
    elif isinstance(value, dict) and value and isinstance(node.get(head), dict):
        for key, item in value.items():
            set_key(node[head], [str(key)], item, sub_model)
    else:
        node[head] = copy.deepcopy(value)
