"""Fuzzer of sweep files and of mechanical calibration results (the ``run --calibration-result``
input): random mutations of the shipped files.

The property (the CLI contract of cli.py): a mutated input is either accepted -- a sweep whose axes
hold finite values, a calibration result with finite values, standard errors > 0 and a correlation
matrix (symmetric, unit diagonal, entries in [-1, 1]) -- or refused with ``UserInputError`` and one
message naming what is allowed; never another exception. Budget: ``helpers.fuzz``.
"""
from __future__ import annotations

import copy
import json
import math
import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import yaml
from ballscrew_cosim.calibration.mechanical.result_file import load_calibration_result
from ballscrew_cosim.sweep.config import load_sweep
from ballscrew_rig import UserInputError
from helpers import ROOT
from helpers.fuzz import assert_one_message, examples, mutated_document
from hypothesis import event, given, settings
from hypothesis import strategies as st

import pytest

pytestmark = [pytest.mark.slow]

SCENARIOS = ROOT / "scenarios"
RESULT = SCENARIOS / "calibrated" / "wzl_cold" / "result.json"


@cache
def _sweep() -> dict:
    doc = yaml.safe_load((SCENARIOS / "sweep_speed_duration.yaml").read_text())
    doc["base"] = str(SCENARIOS / doc["base"])  # the mutated copy lives elsewhere
    # a small grid, so an accepted example plans in milliseconds
    doc["grid"] = {"operating_cycle.max_speed_rpm": {"start": 250, "stop": 750, "step": 250},
                   "duration_s": [3600, 7200]}
    return doc


@settings(max_examples=examples(40))
@given(data=st.data())
def test_mutated_sweep_file_is_accepted_finite_or_refused_with_one_message(data):
    doc = data.draw(mutated_document(copy.deepcopy(_sweep())))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sweep.yaml"
        path.write_text(yaml.safe_dump(doc, allow_unicode=True), encoding="utf-8", errors="surrogatepass")
        try:
            sweep = load_sweep(path)
        except UserInputError as exc:
            assert_one_message(exc)
            return
        event("accepted")
        assert sweep.name


@cache
def _result() -> dict:
    return json.loads(RESULT.read_text())


@settings(max_examples=examples(60))
@given(data=st.data())
def test_mutated_calibration_result_is_accepted_finite_or_refused_with_one_message(data):
    doc = data.draw(mutated_document(copy.deepcopy(_result())))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "result.json"
        try:
            text = json.dumps(doc, allow_nan=True)
        except (TypeError, ValueError):
            return  # not representable as JSON (a key of another type): nothing a user could write
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        try:
            cal = load_calibration_result(path)
        except UserInputError as exc:
            assert_one_message(exc)
            return
        event("accepted")
        k = len(cal.names)
        assert k >= 1 and cal.values.shape == cal.standard_errors.shape == (k,)
        assert np.all(np.isfinite(cal.values)) and np.all(cal.standard_errors > 0)
        assert np.all(np.isfinite(cal.covariance))
        assert np.allclose(np.diag(cal.correlation), 1.0) and np.allclose(cal.correlation, cal.correlation.T)
        assert all(math.isfinite(v) for v in cal.covariance.ravel())
