"""Turn a pydantic ValidationError into one message a user can act on.

The message names the key (as a dotted path), the value given and what is allowed; for an
unknown key it suggests the closest allowed key.
"""
from __future__ import annotations

import difflib
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from .safe_yaml import UserInputError, _short


class StrictModel(BaseModel):
    """Base of every typed input object: unknown keys are errors, objects are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


def _dotted(loc: tuple[Any, ...]) -> str:
    parts: list[str] = []
    for item in loc:
        if isinstance(item, int):
            parts.append(f"[{item}]")
        else:
            parts.append(("." if parts else "") + str(item))
    return "".join(parts) or "<top level>"


def _allowed_keys(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    """Field names allowed at the mapping that holds loc[-1] (best effort through nested models)."""
    current: Any = model
    for item in loc[:-1]:
        if isinstance(item, int) or current is None:
            continue
        fields = getattr(current, "model_fields", None)
        if not fields or item not in fields:
            return []
        annotation = fields[item].annotation
        current = model_in(annotation)
    fields = getattr(current, "model_fields", None)
    return sorted(fields) if fields else []


def model_in(annotation: Any) -> Any:
    """The pydantic model class inside a field annotation (``Model``, ``Model | None``, ...), or None."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()) or ():
        found = model_in(arg)
        if found is not None:
            return found
    return None


def describe_validation_error(exc: ValidationError, model: type[BaseModel], where: str) -> str:
    """One message for the first error of ``exc`` (the one a user fixes first).

    Parameters
    ----------
    exc
        The pydantic error.
    model
        The model that was validated (to list allowed keys).
    where
        The file the input came from.
    """
    errors = exc.errors(include_url=False)
    # An unknown key is usually a typo that also makes a required key "missing": report it first.
    err = next((e for e in errors if e.get("type") == "extra_forbidden"), errors[0])
    loc = tuple(err.get("loc", ()))
    key = _dotted(loc)
    value = err.get("input")
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        allowed = _allowed_keys(model, loc)
        name = str(loc[-1]) if loc else ""
        close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.6)
        hint = f" Did you mean '{close[0]}'?" if close else ""
        return (f"{where}: unknown key '{key}'.{hint} Allowed keys here: {', '.join(allowed) or '(none)'}")
    if kind == "missing":
        return f"{where}: missing key '{key}'; allowed: it is required"
    msg = err.get("msg", "invalid value")
    ctx = err.get("ctx") or {}
    if kind in {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}:
        bound = next(iter(ctx.values()), "")
        words = {"greater_than": "greater than", "greater_than_equal": "at least",
                 "less_than": "less than", "less_than_equal": "at most"}[kind]
        return f"{where}: key '{key}' has value {_short(value)}; allowed: a number {words} {bound}"
    if kind == "finite_number":
        return f"{where}: key '{key}' has value {_short(value)}; allowed: a finite number (not nan or inf)"
    if kind == "literal_error" or kind == "enum":
        expected = ctx.get("expected", "")
        return f"{where}: key '{key}' has value {_short(value)}; allowed: {expected}"
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    return f"{where}: key '{key}' has value {_short(value)}; {msg}"


def validate_or_raise(model: type[BaseModel], data: dict[str, Any], where: str) -> Any:
    """Validate ``data`` as ``model``; raise :class:`UserInputError` with one message on failure."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise UserInputError(describe_validation_error(exc, model, where)) from None
