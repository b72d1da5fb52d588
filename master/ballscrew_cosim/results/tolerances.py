"""Tolerance rules of ``ballscrew compare``: the shipped defaults (``tolerances.yaml``, package
data) and a user's overrides, matched to quantity keys by shell-glob patterns."""
from __future__ import annotations

import fnmatch
from importlib import resources
from pathlib import Path

from ballscrew_rig import UserInputError, load_yaml_mapping
from ballscrew_rig.validation import StrictModel, validate_or_raise
from pydantic import Field

DEFAULTS_FILE = "tolerances.yaml"


class RuleFields(StrictModel):
    """One rule as written: any field left out keeps the value of the rule it overrides."""

    abs: float | None = Field(None, ge=0, description="absolute tolerance, in the quantity's unit")
    rel: float | None = Field(None, ge=0, description="relative tolerance (of |reference|; series: of max|reference|)")
    time_s: float | None = Field(None, ge=0, description="time series: half-width of the tube in time [s]")


class ToleranceFile(StrictModel):
    """A tolerance file: keys to leave out, and rules per key pattern (later rules win)."""

    ignore: list[str] = Field(default_factory=list, description="key patterns not compared")
    rules: dict[str, RuleFields] = Field(default_factory=dict, description="key pattern -> tolerances")


class Tolerance(StrictModel):
    """The tolerance a key gets, every field filled in."""

    abs: float
    rel: float
    time_s: float
    rule: str = Field(description="the pattern that set it last")

    def allowed(self, reference: float) -> float:
        """The allowed deviation of a number from ``reference``: max(abs, rel * |reference|)."""
        return max(self.abs, self.rel * abs(reference))


def matches(pattern: str, key: str) -> bool:
    """Whether ``pattern`` matches ``key`` whole or its last dotted part (case-sensitive)."""
    return fnmatch.fnmatchcase(key, pattern) or fnmatch.fnmatchcase(key.rsplit(".", 1)[-1], pattern)


class Tolerances:
    """The rules in force: the shipped defaults, then each user file in order."""

    def __init__(self, files: list[ToleranceFile]) -> None:
        self.ignore = [p for f in files for p in f.ignore]
        self.rules = [(pattern, fields) for f in files for pattern, fields in f.rules.items()]
        if not any(p == "*" and all(v is not None for v in (r.abs, r.rel, r.time_s)) for p, r in self.rules[:1]):
            raise UserInputError("tolerances: the first rule must be '*' with abs, rel and time_s")

    def ignored(self, key: str) -> bool:
        return any(matches(p, key) for p in self.ignore)

    def for_key(self, key: str) -> Tolerance:
        """The tolerance of ``key``: the matching rules applied in order, field by field."""
        values: dict[str, float] = {}
        rule = "*"
        for pattern, fields in self.rules:
            if matches(pattern, key):
                values.update(fields.model_dump(exclude_none=True))
                rule = pattern
        return Tolerance(**values, rule=rule)


def default_file() -> ToleranceFile:
    """The shipped default rules (``ballscrew_cosim/results/tolerances.yaml``)."""
    path = resources.files("ballscrew_cosim.results") / DEFAULTS_FILE
    with resources.as_file(path) as p:
        return read_file(p)


def read_file(path: Path | str) -> ToleranceFile:
    """Read and validate a tolerance file (exit 2 with the key and value on any mistake)."""
    path = Path(path)
    return validate_or_raise(ToleranceFile, load_yaml_mapping(path, "tolerance"), f"tolerance file '{path}'")


def load_tolerances(user_files: list[Path | str] = (), user_rules: dict | None = None) -> Tolerances:
    """The defaults, then ``user_files`` in order, then ``user_rules`` (a mapping like a file's)."""
    files = [default_file()] + [read_file(p) for p in user_files]
    if user_rules:
        files.append(validate_or_raise(ToleranceFile, user_rules, "tolerances"))
    return Tolerances(files)
