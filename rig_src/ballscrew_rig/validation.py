"""Turn a pydantic ValidationError into one message a user can act on.

The message names the key (as a dotted path), the value given and what is allowed; for an
unknown key it suggests the closest allowed key. A check over several keys raises
:class:`InputValueError` naming the key it reports (never the whole mapping as the value).
Numbers are strict: ``true`` or text (``"300"``, ``"3_0_0"``) where a number belongs is refused.
"""
from __future__ import annotations

import difflib
import types
import typing
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .safe_yaml import UserInputError, _short


class InputValueError(ValueError):
    """A check of a model found ``key`` (dotted, relative to the model; "" in a field validator: the
    field itself) = ``value`` not allowed.

    Raise it from a pydantic validator; :func:`describe_validation_error` names the key with the
    model's own location in front, the value and ``allowed``.
    """

    def __init__(self, key: str, value: Any, allowed: str) -> None:
        super().__init__(f"key '{key}' has value {_short(value)}; allowed: {allowed}")
        self.key, self.value, self.allowed = key, value, allowed


def _numeric(annotation: Any) -> bool:
    """Whether a scalar slot of this annotation takes a number."""
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        return _numeric(args[0])
    if origin in (Union, types.UnionType):
        return any(_numeric(a) for a in args)
    return annotation in (int, float)


def _admits(annotation: Any, value: bool | str) -> bool:
    """Whether ``annotation`` takes this bool or str as it is (not converted to a number)."""
    origin, args = get_origin(annotation), get_args(annotation)
    if annotation is Any or annotation is object:
        return True
    if origin is Annotated:
        return _admits(args[0], value)
    if origin in (Union, types.UnionType):
        return any(_admits(a, value) for a in args)
    if origin is Literal:
        return any(type(a) is type(value) and a == value for a in args)
    if annotation in (int, float, type(None)):
        return False
    return not (annotation is bool and isinstance(value, str)) and not (annotation is str and isinstance(value, bool))


def _containers(annotation: Any, kind: type) -> list[Any]:
    """The arms of ``annotation`` that are ``kind`` containers (list/tuple or dict)."""
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        return _containers(args[0], kind)
    if origin in (Union, types.UnionType):
        return [c for a in args for c in _containers(a, kind)]
    if kind is list and origin in (list, tuple, typing.Sequence):
        return [annotation]
    if kind is dict and origin is dict:
        return [annotation]
    return []


def _not_a_number(annotation: Any, value: Any, key: str) -> InputValueError | None:
    """The first bool or text given where ``annotation`` wants a number (inside lists and dicts too)."""
    if isinstance(value, (bool, str)):
        if _numeric(annotation) and not _admits(annotation, value):
            what = "true/false" if isinstance(value, bool) else "text"
            return InputValueError(key, value, f"a number, not {what} (write 300 or 1.5e-3, without quotes or "
                                               "underscores)")
        return None
    if isinstance(value, (list, tuple)):
        for arm in _containers(annotation, list):
            args = get_args(arm)
            for i, item in enumerate(value):
                if get_origin(arm) is tuple and args and args[-1] is not Ellipsis:
                    item_ann = args[i] if i < len(args) else Any
                else:
                    item_ann = args[0] if args else Any
                found = _not_a_number(item_ann, item, f"{key}[{i}]")
                if found is not None:
                    return found
    elif isinstance(value, dict):
        for arm in _containers(annotation, dict):
            args = get_args(arm)
            for k, item in value.items():
                found = _not_a_number(args[1] if len(args) == 2 else Any, item, f"{key}.{k}")
                if found is not None:
                    return found
    return None


PosFloat = Field(gt=0, allow_inf_nan=False)
"""A positive finite number (most rig values: lengths, masses, coefficients)."""


class StrictModel(BaseModel):
    """Base of every typed input object: unknown keys are errors, objects are immutable, numbers
    are numbers (no bool, no text converted to a number)."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)

    @model_validator(mode="before")
    @classmethod
    def _strict_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for name, field in cls.model_fields.items():
                aliases = [name] + list(getattr(field.validation_alias, "choices", None) or [])
                for key in aliases:
                    if isinstance(key, str) and key in data:
                        found = _not_a_number(field.annotation, data[key], key)
                        if found is not None:
                            raise found
        return data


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


def _description(model: type[BaseModel], loc: tuple[Any, ...]) -> str:
    """The ``description`` of the field at ``loc`` (best effort through nested models), or ""."""
    current: Any = model
    field = None
    for item in loc:
        fields = getattr(current, "model_fields", None)
        if isinstance(item, int) or not fields:
            continue
        field = fields.get(item)
        if field is None:
            return ""
        current = model_in(field.annotation)
    return (field.description or "") if field is not None else ""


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
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, InputValueError):
        full = _dotted(loc + (tuple(cause.key.split(".")) if cause.key else ()))
        return f"{where}: key '{full}' has value {_short(cause.value)}; allowed: {cause.allowed}"
    if kind == "extra_forbidden":
        allowed = _allowed_keys(model, loc)
        name = str(loc[-1]) if loc else ""
        close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.6)
        hint = f" Did you mean '{close[0]}'?" if close else ""
        return (f"{where}: unknown key '{key}'.{hint} allowed keys here: {', '.join(allowed) or '(none)'}")
    if kind == "missing":
        return f"{where}: missing key '{key}'; allowed: it is required"
    msg = err.get("msg", "invalid value")
    ctx = err.get("ctx") or {}
    if kind in {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}:
        bound = next(iter(ctx.values()), "")
        words = {"greater_than": "greater than", "greater_than_equal": "at least",
                 "less_than": "less than", "less_than_equal": "at most"}[kind]
        why = _description(model, loc)
        return f"{where}: key '{key}' has value {_short(value)}; allowed: a number {words} {bound}" + \
            (f" ({why})" if why else "")
    if kind == "finite_number":
        return f"{where}: key '{key}' has value {_short(value)}; allowed: a finite number (not nan or inf)"
    if kind == "literal_error" or kind == "enum":
        expected = ctx.get("expected", "")
        return f"{where}: key '{key}' has value {_short(value)}; allowed: {expected}"
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if "allowed" not in msg:  # pydantic's own words: "Input should be a valid string" -> "allowed: a valid string"
        msg = "allowed: " + (msg[len("Input should be "):] if msg.startswith("Input should be ") else msg)
    if isinstance(value, dict) and kind == "value_error":  # a check over a mapping: its message names the keys
        return f"{where}: {msg}" if not loc else f"{where}: key '{key}': {msg}"
    return f"{where}: key '{key}' has value {_short(value)}; {msg}"


def validate_or_raise(model: type[BaseModel], data: dict[str, Any], where: str) -> Any:
    """Validate ``data`` as ``model``; raise :class:`UserInputError` with one message on failure."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise UserInputError(describe_validation_error(exc, model, where)) from None
