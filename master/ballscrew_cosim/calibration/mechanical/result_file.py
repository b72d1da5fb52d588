"""Reading a mechanical calibration's ``result.json`` for a run's prediction band: parsed once into
a typed object, every value checked before the run (a mistake costs no run time)."""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from ballscrew_rig import UserInputError
from ballscrew_rig.safe_yaml import check_input_path
from pydantic import BaseModel, ConfigDict, Field, ValidationError

MAX_RESULT_BYTES = 10_000_000
"""A result.json of 100 parameters is well under 1 MB; a larger file is not one."""
ALLOWED = "the result.json of `ballscrew calibrate` (stage: mechanical)"


@dataclass
class Calibration:
    """A mechanical calibration result: the fitted values, their standard errors and correlation."""

    path: Path
    names: list[str]
    targets: dict[str, list[str]]
    values: np.ndarray
    standard_errors: np.ndarray
    correlation: np.ndarray
    rig_sha256: str | None = None

    @property
    def covariance(self) -> np.ndarray:
        return np.outer(self.standard_errors, self.standard_errors) * self.correlation


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes (hex): ties a calibration result to its rig file and load test."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class _ResultFile(BaseModel):
    """The keys of result.json that a band needs (the others are ignored)."""

    model_config = ConfigDict(extra="ignore")
    stage: Literal["mechanical"]
    parameters: list[str] = Field(min_length=1, max_length=1000)
    calibrated_values: dict[str, float]
    standard_errors: dict[str, float]
    correlation: list[list[float]]
    targets: dict[str, list[str]] = Field(default_factory=dict)
    rig_sha256: str | None = None


def _read_json(path: Path, where: str):
    check_input_path(path, "calibration result", ALLOWED)
    size = path.stat().st_size
    if size > MAX_RESULT_BYTES:
        raise UserInputError(f"{where}: {size} bytes; allowed: {ALLOWED} (at most {MAX_RESULT_BYTES} bytes)")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserInputError(f"{where} is not readable JSON ({exc}); allowed: {ALLOWED}") from None


def _parse(data, where: str) -> _ResultFile:
    if not isinstance(data, dict):
        raise UserInputError(f"{where}: a JSON {type(data).__name__}; allowed: {ALLOWED} (a JSON object)")
    stage = data.get("stage")
    if stage != "mechanical":
        raise UserInputError(f"{where}: key 'stage' is {stage!r}; allowed: 'mechanical' (a thermal calibration has "
                             "no parameter covariance)")
    try:
        return _ResultFile.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(x) for x in err["loc"])
        raise UserInputError(f"{where}: key '{key}' has value {err.get('input')!r} ({err['msg']}); allowed: "
                             f"{ALLOWED}") from None


def _checked_arrays(r: _ResultFile, where: str):
    """Values, standard errors and correlation as arrays, each checked."""
    names = r.parameters
    for key, table in (("calibrated_values", r.calibrated_values), ("standard_errors", r.standard_errors)):
        missing = [n for n in names if n not in table]
        if missing:
            raise UserInputError(f"{where}: key '{key}' has no value for {missing[0]!r}; allowed: one per parameter")
    values = np.array([r.calibrated_values[n] for n in names])
    se = np.array([r.standard_errors[n] for n in names])
    for i, n in enumerate(names):
        if not np.isfinite(values[i]):
            raise UserInputError(f"{where}: key 'calibrated_values.{n}' has value {values[i]!r}; allowed: a finite number")
        limit = 1e6 * max(abs(values[i]), 1.0)
        if not (np.isfinite(se[i]) and 0 < se[i] <= limit):
            raise UserInputError(f"{where}: key 'standard_errors.{n}' has value {se[i]!r}; allowed: a standard error "
                                 f"> 0 and <= {limit:.4g} (0 or less is no uncertainty; a parameter the fit did not "
                                 "determine has no band)")
    k = len(names)
    rows = [len(row) for row in r.correlation]
    if rows != [k] * k:  # ragged rows too (np.array would refuse them with a ValueError)
        raise UserInputError(f"{where}: key 'correlation' has rows of lengths {rows}; allowed: {k} rows of {k} "
                             f"for {k} parameters")
    corr = np.array(r.correlation, dtype=float)
    if not (np.all(np.isfinite(corr)) and np.allclose(np.diag(corr), 1.0, atol=1e-9)
            and np.allclose(corr, corr.T, atol=1e-9) and np.all(np.abs(corr) <= 1 + 1e-9)):
        raise UserInputError(f"{where}: key 'correlation' is {corr.tolist()}; allowed: a symmetric matrix with 1 on the "
                             "diagonal and entries in [-1, 1]")
    if np.min(np.linalg.eigvalsh(corr)) < -1e-9:
        raise UserInputError(f"{where}: key 'correlation' is not positive semi-definite (smallest eigenvalue "
                             f"{np.min(np.linalg.eigvalsh(corr)):.3g}); allowed: a correlation matrix")
    return values, se, corr


def load_calibration_result(path: Path | str) -> Calibration:
    """The :class:`Calibration` of a mechanical calibration's result.json.

    Raises
    ------
    UserInputError
        Not a regular readable file (a FIFO or /dev/zero are refused at once), too large, not JSON,
        a missing or mistyped key, a standard error <= 0 or absurdly large, or a correlation that is
        not one (each message names the key, the value and what is allowed).
    """
    path = Path(path)
    where = f"calibration result '{path}'"
    r = _parse(_read_json(path, where), where)
    values, se, corr = _checked_arrays(r, where)
    targets = {n: list(r.targets.get(n, [n])) for n in r.parameters}
    return Calibration(path, list(r.parameters), targets, values, se, corr, r.rig_sha256)
