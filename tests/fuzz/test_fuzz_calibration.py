"""Fuzzer of the calibration's inputs: random mutations of the shipped calibration files,
of measured logs and load tests, and of checkpoints.

The property (the CLI contract of cli.py): an input is either accepted and leads
to finite numbers (targets, ambient, search box; a checkpoint's swarm moves to finite positions in
the unit cube), or refused with ``UserInputError`` and one message (one line, naming what is
allowed); never another exception. The validators run in-process for speed; a few mutated logs go
through the ``ballscrew`` CLI in a subprocess (exit 0 with a finite cost, or exit 2 with one line on
stderr, never a traceback).

Budget: ``helpers.fuzz`` profiles, derandomised and small in CI (each test ``examples(N)``);
``pytest --fuzz-long`` multiplies the examples by 40 with random seeds.
"""
from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
import yaml
from ballscrew_cosim.calibration.measured_data import load_measured
from ballscrew_cosim.calibration.mechanical.config import (
    load_mechanical_calibration,
    read_load_test,
)
from ballscrew_cosim.calibration.thermal import checkpoint as ckpt
from ballscrew_cosim.calibration.thermal.calibrate import build_problem, calibrate
from ballscrew_cosim.calibration.thermal.config import load_calibration
from ballscrew_cosim.calibration.thermal.pso import ParticleSwarm
from ballscrew_rig import UserInputError
from helpers import ROOT
from helpers.calibration import write_small_calibration
from helpers.fuzz import (
    NASTY_TEXT,
    NASTY_VALUES,
    SCALES,
    assert_one_message,
    examples,
    mutated_document,
    parent_of,
    paths_of,
)
from hypothesis import event, given, settings
from hypothesis import strategies as st

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

SCENARIOS = ROOT / "scenarios"
THERMAL_FILES = ("calibration_bearings.yaml", "calibration_nuts.yaml")
MECHANICAL_FILES = ("calibration_mechanical.yaml", "calibration_wzl_cold.yaml")
LOGS = ("twin_500rpm.csv", "twin_1000rpm.csv")
LOAD_TEST = "twin_load_test.csv"
BALLSCREW = str(Path(sys.executable).parent / "ballscrew")
HANG_BOUND_S = 600  # not a timing assertion: only the bound after which a hang counts as a failure


@st.composite
def mutated_csv(draw, lines: tuple[str, ...]) -> str:
    """1-4 edits of a CSV's lines: drop / duplicate / swap / shuffle rows, a nasty cell, a renamed or
    dropped column, a truncated file, an empty file."""
    lines = list(lines)
    rng_rows = st.integers(1, max(1, len(lines) - 1))
    for _ in range(draw(st.integers(1, 4))):
        if len(lines) < 2:
            break
        op = draw(st.sampled_from(["drop", "dup", "swap", "shuffle", "cell", "cell", "time", "header", "dropcol",
                                   "truncate", "empty", "keep_head"]))
        i = min(draw(rng_rows), len(lines) - 1)
        if op == "drop":
            del lines[i]
        elif op == "dup":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = min(draw(rng_rows), len(lines) - 1)
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "shuffle":
            body = lines[1:]
            np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1))).shuffle(body)
            lines = lines[:1] + body
        elif op in ("cell", "time"):
            cells = lines[i].split(",")
            col = 0 if op == "time" else draw(st.integers(0, len(cells) - 1))
            cells[col] = draw(NASTY_TEXT)
            lines[i] = ",".join(cells)
        elif op == "header":
            cells = lines[0].split(",")
            cells[draw(st.integers(0, len(cells) - 1))] = draw(st.sampled_from(["", "t", "T99", "time_s", "T1", "x y"]))
            lines[0] = ",".join(cells)
        elif op == "dropcol":
            col = draw(st.integers(0, len(lines[0].split(",")) - 1))
            lines = [",".join(c for k, c in enumerate(line.split(",")) if k != col) for line in lines]
        elif op == "truncate":
            text = "\n".join(lines)
            return text[:draw(st.integers(0, len(text)))]
        elif op == "empty":
            return ""
        elif op == "keep_head":
            lines = lines[:draw(st.integers(1, 4))]
    return "\n".join(lines) + "\n"


@lru_cache(maxsize=None)
def _lines(path: Path) -> tuple[str, ...]:
    return tuple(path.read_text().splitlines())


def _absolute_logs(doc: dict) -> dict:
    """The shipped file with its log paths made absolute (the mutated copy lives elsewhere)."""
    doc = copy.deepcopy(doc)
    for e in doc.get("experiments", []):
        e["log"] = str(SCENARIOS / e["log"])
    if "load_test" in doc:
        doc["load_test"]["data"] = str(SCENARIOS / doc["load_test"]["data"])
    return doc


@lru_cache(maxsize=None)
def _shipped(name: str) -> dict:
    return _absolute_logs(yaml.safe_load((SCENARIOS / name).read_text()))


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    return path


def _assert_finite_problem(cal) -> None:
    problem = build_problem(cal)
    for case, target in zip(problem.cases, problem.targets):
        assert target.shape == (len(case.times_s), len(cal.sensors)) and target.size > 0
        assert np.all(np.isfinite(target)) and math.isfinite(case.ambient_K) and case.ambient_K > 0
    assert np.all(np.isfinite(problem.box.to_unit(cal.start_values())))
    assert problem.options.particles >= 2


# -- calibration files ------------------------------------------------------------------------------

@settings(max_examples=examples(40))
@given(name=st.sampled_from(THERMAL_FILES), data=st.data())
def test_mutated_thermal_calibration_file_is_accepted_finite_or_refused_with_one_message(name, data):
    doc = data.draw(mutated_document(_shipped(name)))
    with tempfile.TemporaryDirectory() as folder:
        path = _write(Path(folder), "cal.yaml", yaml.safe_dump(doc, allow_unicode=True))
        try:
            cal = load_calibration(path)
            _assert_finite_problem(cal)
            event("accepted")
        except UserInputError as exc:
            assert_one_message(exc)


@settings(max_examples=examples(25))
@given(name=st.sampled_from(MECHANICAL_FILES), data=st.data())
def test_mutated_mechanical_calibration_file_is_accepted_finite_or_refused_with_one_message(name, data):
    doc = data.draw(mutated_document(_shipped(name)))
    with tempfile.TemporaryDirectory() as folder:
        path = _write(Path(folder), "cal.yaml", yaml.safe_dump(doc, allow_unicode=True))
        try:
            cal = load_mechanical_calibration(path)
            assert all(math.isfinite(b.lower) and math.isfinite(b.upper) for b in cal.parameters.values())
            event("accepted")
        except UserInputError as exc:
            assert_one_message(exc)


# -- measured logs and load tests -------------------------------------------------------------------

THREE_HOURS_EVERY_MINUTE = 60.0 * np.arange(1, 181)
"""The compared instants of the shipped files (compare_every_s 60 s over 3 h) [s]."""


@settings(max_examples=examples(60))
@given(name=st.sampled_from(LOGS), data=st.data(), butterworth=st.booleans())
def test_mutated_log_is_accepted_finite_or_refused_with_one_message(name, data, butterworth):
    text = data.draw(mutated_csv(_lines(SCENARIOS / "calibration_data" / name)))
    with tempfile.TemporaryDirectory() as folder:
        path = _write(Path(folder), "log.csv", text)
        try:
            log, target = load_measured(path, ["T13", "T14", "T15", "T16"], THREE_HOURS_EVERY_MINUTE,
                                        offset_window_s=30.0, filter_cutoff_period_s=120.0 if butterworth else None)
        except UserInputError as exc:
            assert_one_message(exc)
            return
    event("accepted")
    assert target.shape == (len(THREE_HOURS_EVERY_MINUTE), 4) and np.all(np.isfinite(target))
    assert np.all(np.isfinite(log.temperatures_degC)) and math.isfinite(log.ambient_degC)
    assert np.all(np.diff(log.time_s) > 0) and log.time_s[0] == 0.0


@settings(max_examples=examples(30))
@given(data=st.data())
def test_mutated_load_test_is_accepted_finite_or_refused_with_one_message(data):
    text = data.draw(mutated_csv(_lines(SCENARIOS / "calibration_data" / LOAD_TEST)))
    with tempfile.TemporaryDirectory() as folder:
        path = _write(Path(folder), "load.csv", text)
        try:
            frame = read_load_test(path)
        except UserInputError as exc:
            assert_one_message(exc)
            return
    event("accepted")
    values = frame[["axial_load_N", "displacement_um", "weight"]].to_numpy(dtype=float)
    assert len(frame) >= 1 and np.all(np.isfinite(values)) and np.all(frame["weight"] > 0)


# -- checkpoints ------------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def _checkpointed() -> tuple[str, str]:
    """A two-iteration serial calibration on the lumped stand-in: (its file, its checkpoint text)."""
    folder = Path(tempfile.mkdtemp(prefix="fuzz_ckpt_"))
    path = write_small_calibration(folder, iterations=2)
    calibrate(load_calibration(path), out_dir=folder / "out", report_outputs=False, log=lambda s: None)
    return str(path), (folder / "out" / ckpt.FILE_NAME).read_text()


@lru_cache(maxsize=None)
def _problem():
    return build_problem(load_calibration(_checkpointed()[0]))


@st.composite
def mutated_checkpoint(draw) -> str:
    text = _checkpointed()[1]
    if draw(st.integers(0, 4)) == 0:                          # the text: truncated or a byte changed
        i = draw(st.integers(0, len(text) - 1))
        return text[:i] if draw(st.booleans()) else text[:i] + draw(st.sampled_from("{}[],:\"0-9eE.aN ")) + text[i + 1:]
    doc = json.loads(text)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths_of(doc)))
        parent, key = parent_of(doc, path), path[-1]
        op = draw(st.sampled_from(["replace", "scale", "delete", "truncate", "append"]))
        value = parent[key]
        if op == "replace":
            parent[key] = draw(NASTY_VALUES)
        elif op == "scale" and isinstance(value, (int, float)) and not isinstance(value, bool):
            parent[key] = value * draw(SCALES)
        elif op == "delete":
            del parent[key]
        elif op == "truncate" and isinstance(value, list) and value:
            parent[key] = value[:draw(st.integers(0, len(value) - 1))]
        elif op == "append" and isinstance(value, list):
            parent[key] = value + [copy.deepcopy(value[-1]) if value else 0.5]
    return json.dumps(doc)


@settings(max_examples=examples(60))
@given(text=mutated_checkpoint(), costs=st.lists(st.floats(0, 10), min_size=1, max_size=1))
def test_mutated_checkpoint_is_accepted_and_moves_finite_or_refused_with_one_message(text, costs):
    problem = _problem()
    o, d = problem.options, len(problem.names)
    with tempfile.TemporaryDirectory() as folder:
        path = _write(Path(folder), ckpt.FILE_NAME, text)
        try:
            state = ckpt.load(path, problem.fingerprint(), o.particles, d, o.max_velocity)
        except UserInputError as exc:
            assert_one_message(exc)
            return
    event("accepted")
    swarm = ParticleSwarm.from_state(d, o, state)
    swarm.tell(np.full(o.particles, costs[0]))
    s = swarm.state
    assert np.all((s.x >= 0) & (s.x <= 1)) and np.all(np.abs(s.v) <= o.max_velocity + 1e-12)
    assert math.isfinite(s.gbest_f) and len(s.history) == s.iteration


# -- through the CLI --------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def _cli_calibration() -> Path:
    """A one-iteration serial calibration on the lumped stand-in (exit 0 in a few seconds if accepted)."""
    return write_small_calibration(Path(tempfile.mkdtemp(prefix="fuzz_cli_")), iterations=1)


@pytest.mark.timeout(1200)
@settings(max_examples=examples(3))
@given(data=st.data())
def test_cli_with_a_mutated_log_exits_0_finite_or_2_with_one_line(data):
    path = _cli_calibration()
    log = path.parent / "logs" / "twin_500rpm.csv"
    original = log.read_text()
    text = data.draw(mutated_csv(tuple(original.splitlines())))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT / "tests"), os.environ.get("PYTHONPATH")])))
    with tempfile.TemporaryDirectory() as out:
        try:
            _write(log.parent, log.name, text)
            proc = subprocess.run([BALLSCREW, "calibrate", str(path), "--out", out, "--no-resume"],
                                  capture_output=True, text=True, env=env, timeout=HANG_BOUND_S)
        finally:
            log.write_text(original)
        assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
        event(f"exit {proc.returncode}")
        if proc.returncode == 0:
            assert math.isfinite(json.loads((Path(out) / "result.json").read_text())["best_cost"])
        else:
            lines = [line for line in proc.stderr.splitlines() if line.strip()]
            assert proc.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), proc.stderr[-3000:]
