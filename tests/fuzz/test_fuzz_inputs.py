"""Fuzzer of the input files: random mutations of the shipped scenarios and of the shipped rig.

Mutations: delete a key, replace a value by junk of another type (None, bools, huge / tiny / negative
integers and floats, nan, inf, text with control characters, numeric-looking text such as "3_0_0"),
add an unknown key, nest junk lists and mappings, insert random characters into the YAML text; and,
keeping the structure valid so that the physics checks decide, replace numbers by extreme, negative,
scaled or non-finite ones or add optional number keys (``mutated_numbers``).

Property: :func:`ballscrew_cosim.scenario.load_scenario` (in-process) either returns a
Scenario whose resolved numbers are all finite (and whose rig has positive finite volumes and
surfaces), or raises :class:`ballscrew_rig.UserInputError` with a one-line message; any other
exception is a bug. A handful of examples go through ``ballscrew validate`` in a subprocess: exit 0 or
2, no traceback, at most one line on stderr.

Budget: ``helpers.fuzz`` profiles (CI: few examples, derandomised; ``pytest --fuzz-long``: 40 times more).
"""
from __future__ import annotations

import copy
import math
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from ballscrew_cosim.scenario import Scenario, load_scenario
from ballscrew_rig import UserInputError, default_rig_path
from helpers.fuzz import examples

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

ROOT = Path(__file__).resolve().parents[2]
SCENARIO_FILES = sorted(p for p in (ROOT / "scenarios").glob("*.yaml")
                        if "operating_cycle" in yaml.safe_load(p.read_text(encoding="utf-8")))
RIG_TEXT = default_rig_path().read_text(encoding="utf-8")
RIG_RAW = yaml.safe_load(RIG_TEXT)
SCENARIO_RAWS = {p.name: yaml.safe_load(p.read_text(encoding="utf-8")) for p in SCENARIO_FILES}

# -- junk ------------------------------------------------------------------------------------------
CONTROL = "".join(map(chr, [0, 1, 7, 8, 11, 12, 27, 127, 0x85, 0x9f]))
numbers = st.one_of(
    st.integers(min_value=-(10 ** 30), max_value=10 ** 30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e-300, -1e-300, 1e300, -1e300, 5e-324, 1e-9, 1e9, 2 ** 63, -(2 ** 63), 1e6, 1e7]),
)
texts = st.one_of(
    st.text(max_size=30),
    st.text(alphabet=st.sampled_from(list(CONTROL) + list("ab.:/\\-_ 0")), max_size=10),
    st.sampled_from(["3_0_0", "1e5", "0x10", "010", "1:30", ".nan", "-.inf", "true", "yes", "~", "", ".", "..",
                     "../../etc", "/dev/zero", "/dev/stdin", "nuh", "uh", "preload_only", "wzl_test_rig", "NaN"]),
)
scalars = st.one_of(st.none(), st.booleans(), numbers, texts)
junk = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                     st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                    max_leaves=8)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (keys and list indices) into a nested mapping, the root excluded."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append(prefix + (i,))
            out += _paths(v, prefix + (i,))
    return out


def _parent(root: Any, path: tuple) -> Any:
    node = root
    for part in path[:-1]:
        node = node[part]
    return node


@st.composite
def mutated(draw, raw: dict, count: int = 3) -> dict:
    """``raw`` with 1..count mutations (delete, replace by junk, add an unknown key, wrap in a list)."""
    doc = copy.deepcopy(raw)
    for _ in range(draw(st.integers(1, count))):
        paths = _paths(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, last = _parent(doc, path), path[-1]
        op = draw(st.sampled_from(["delete", "junk", "junk", "number", "number", "unknown", "wrap"]))
        if op == "delete":
            del parent[last]
        elif op == "junk":
            parent[last] = draw(junk)
        elif op == "number":  # the most interesting for physics: a number where a number belongs
            parent[last] = draw(numbers)
        elif op == "unknown" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=8))] = draw(junk)
        elif op == "wrap":
            parent[last] = draw(st.sampled_from([[parent[last]], {"value": parent[last]}, [parent[last]] * 3]))
    return doc


OPTIONAL_SCENARIO_NUMBERS = [
    ("initial_temperature_degC",), ("ambient_degC",), ("operating_cycle", "start_position_mm"),
    ("operating_cycle", "acceleration_rpm_s"), ("operating_cycle", "dwell_s"), ("thermal", "time_increment_s"),
    ("coupling", "exchange_steps"), ("mechanics", "preload_N"), ("mechanics", "load_steps"),
    ("friction", "load_case"), ("load_cases", "nut_position_m"), ("mapping", "minimum_nodes"),
    ("outputs", "record_every_s"), ("outputs", "gif", "frame_interval_s"), ("coupling", "adaptive", "min_step_s"),
    ("coupling", "adaptive", "max_step_s"), ("coupling", "iteration", "max_iterations"),
]
"""Number keys a shipped scenario may leave out: the fuzzer adds them with extreme values."""


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


@st.composite
def mutated_numbers(draw, raw: dict, extra_keys: list[tuple] = ()) -> dict:
    """``raw`` with 1..3 of its numbers (rig: the values of {value, source}) replaced by extreme,
    negative, scaled or non-finite ones, or an optional number key added; the structure stays valid,
    so the physics checks are what decides."""
    doc = copy.deepcopy(raw)
    leaves = [p for p in _paths(doc) if _is_number(_parent(doc, p)[p[-1]])]
    for _ in range(draw(st.integers(1, 3))):
        if extra_keys and draw(st.booleans()):
            path = draw(st.sampled_from(list(extra_keys)))
            node = doc
            for part in path[:-1]:
                node = node.setdefault(part, {}) if isinstance(node, dict) else node
            if isinstance(node, dict):
                node[path[-1]] = draw(numbers)
            continue
        path = draw(st.sampled_from(leaves))
        parent = _parent(doc, path)
        old = parent[path[-1]]
        if not _is_number(old):
            continue
        parent[path[-1]] = draw(st.one_of(numbers, st.sampled_from([-old, old * 10, old / 10, old * 1e6, old * 1e-6,
                                                                    old + 1e-9, 0])))
    return doc


# -- the property ------------------------------------------------------------------------------------
def _numbers(node: Any, path: str = "") -> list[tuple[str, float]]:
    if isinstance(node, dict):
        return [x for k, v in node.items() for x in _numbers(v, f"{path}.{k}")]
    if isinstance(node, (list, tuple)):
        return [x for i, v in enumerate(node) for x in _numbers(v, f"{path}[{i}]")]
    if isinstance(node, (int, float)) and not isinstance(node, bool):
        return [(path, float(node))]
    return []


def check_property(path: Path) -> Scenario | None:
    """load_scenario returns a finite Scenario (with a physical rig) or raises a one-line UserInputError."""
    try:
        scenario = load_scenario(path)
        resolved = scenario.resolved_dict()           # also resolves the cycle against the rig
        rig = scenario.rig_data
    except UserInputError as exc:
        message = str(exc)
        assert message and "\n" not in message, message
        assert "Traceback" not in message
        return None
    bad = [(k, v) for k, v in _numbers(resolved) if not math.isfinite(v)]
    assert not bad, bad
    assert math.isfinite(scenario.initial_temperature_K) and scenario.exchange_steps >= 1
    bad = [(k, v) for k, v in _numbers(rig.model_dump()) if not math.isfinite(v)]
    assert not bad, bad
    for name in rig.component_names():  # an impossible rig (negative volume, ...) is refused at load
        volume, surface = rig.component_volume_m3(name), rig.component_free_surface_m2(name)
        assert 0 < volume < math.inf and 0 < surface < math.inf, (name, volume, surface)
    lo, hi = rig.nut_center_range_m()
    assert lo <= hi
    return scenario


def _write_case(folder: Path, scenario_doc: dict | str, rig_doc: dict | str | None = None) -> Path:
    if rig_doc is not None:
        rig_text = rig_doc if isinstance(rig_doc, str) else yaml.safe_dump(rig_doc, sort_keys=False, allow_unicode=True)
        (folder / "rig.yaml").write_text(rig_text, encoding="utf-8")
    text = scenario_doc if isinstance(scenario_doc, str) else yaml.safe_dump(scenario_doc, sort_keys=False,
                                                                             allow_unicode=True)
    path = folder / "scenario.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    return path


def test_shipped_inputs_satisfy_the_property():
    """The baseline every mutation departs from: each shipped scenario loads and is finite."""
    assert len(SCENARIO_FILES) >= 5
    for path in SCENARIO_FILES:
        assert check_property(path) is not None, path


@settings(max_examples=examples(60))
@given(name=st.sampled_from(sorted(SCENARIO_RAWS)), data=st.data())
def test_mutated_scenarios(name, data):
    raw = SCENARIO_RAWS[name]
    doc = data.draw(st.one_of(mutated(raw), mutated_numbers(raw, OPTIONAL_SCENARIO_NUMBERS)))
    with tempfile.TemporaryDirectory() as tmp:
        check_property(_write_case(Path(tmp), doc))


@settings(max_examples=examples(40))
@given(doc=st.one_of(mutated_numbers(RIG_RAW), mutated(RIG_RAW, count=2)))
def test_mutated_rig(doc):
    scenario = copy.deepcopy(SCENARIO_RAWS["quick.yaml"])
    scenario["rig"] = "rig.yaml"
    with tempfile.TemporaryDirectory() as tmp:
        check_property(_write_case(Path(tmp), scenario, doc))


@settings(max_examples=examples(40))
@given(which=st.sampled_from(["scenario", "rig"]), data=st.data())
def test_mutated_text(which, data):
    """Characters inserted into the YAML text (control characters, YAML syntax, random text)."""
    base = RIG_TEXT if which == "rig" else (ROOT / "scenarios" / "quick.yaml").read_text(encoding="utf-8")
    text = base
    for _ in range(data.draw(st.integers(1, 3))):
        at = data.draw(st.integers(0, len(text)))
        piece = data.draw(st.one_of(st.text(max_size=6), st.sampled_from(list(CONTROL) + [
            ":", "- ", "[", "{", "&a", "*a", "!!python/object:os.system", "\t", "\n  ", "'", '"', "#", "%", "@"])))
        text = text[:at] + piece + text[at:]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if which == "rig":
            scenario = (ROOT / "scenarios" / "quick.yaml").read_text(encoding="utf-8").replace(
                "rig: wzl_test_rig", "rig: rig.yaml")
            check_property(_write_case(folder, scenario, text))
        else:
            check_property(_write_case(folder, text))


@settings(max_examples=examples(3))
@given(doc=mutated(SCENARIO_RAWS["quick.yaml"]))
def test_cli_validate_on_mutated_scenarios(doc):
    """What a user sees: exit 0 (OK line) or 2 (one line), never a traceback."""
    with tempfile.TemporaryDirectory() as tmp:
        path = _write_case(Path(tmp), doc)
        proc = subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", "validate", str(path)],
                              capture_output=True, text=True, timeout=300)
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr, proc.stderr
    assert proc.returncode in (0, 2), proc.stderr
    if proc.returncode == 2:
        assert len(proc.stderr.strip().splitlines()) == 1 and "allowed" in proc.stderr, proc.stderr
    else:
        assert proc.stderr.strip() == "" and ": OK" in proc.stdout


@pytest.mark.parametrize("junk_value", [True, "3_0_0", "\x07"])
def test_cli_validate_fixed_junk_for_a_number(tmp_path, junk_value):
    """Deterministic companion of the fuzzer: one junk value for duration_s, a single subprocess each."""
    doc = copy.deepcopy(SCENARIO_RAWS["quick.yaml"])
    doc["duration_s"] = junk_value
    path = _write_case(tmp_path, doc)
    proc = subprocess.run([sys.executable, "-m", "ballscrew_cosim.cli", "validate", str(path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "duration_s" in proc.stderr and "allowed" in proc.stderr
