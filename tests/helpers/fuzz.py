"""The fuzzer's budget: a small, derandomised (fixed-seed) budget in CI, a deep one with
``pytest --fuzz-long``. Fuzz tests use ``@settings(FUZZ)`` or ``fuzz_settings(...)``; the profile
chosen at start-up sets the number of examples and the deadline."""
from __future__ import annotations

import copy

from ballscrew_rig import UserInputError
from hypothesis import HealthCheck, event, settings
from hypothesis import strategies as st

CI_EXAMPLES = 25
LONG_EXAMPLES = 1000


def register_profiles(long: bool) -> None:
    common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
                  print_blob=True)
    settings.register_profile("ci", max_examples=CI_EXAMPLES, derandomize=True, database=None, **common)
    settings.register_profile("long", max_examples=LONG_EXAMPLES, derandomize=False, **common)
    settings.load_profile("long" if long else "ci")


def examples(ci: int) -> int:
    """``ci`` examples in CI, scaled up by LONG_EXAMPLES / CI_EXAMPLES with ``--fuzz-long``."""
    return ci * LONG_EXAMPLES // CI_EXAMPLES if settings().max_examples == LONG_EXAMPLES else ci


# -- mutations of input documents (YAML / JSON), shared by the input fuzzers -----------------------

def assert_one_message(exc: UserInputError) -> None:
    message = str(exc)
    event("refused")
    assert message.strip() and "\n" not in message, repr(message)
    assert "allowed" in message, message


NASTY_TEXT = st.sampled_from(["nan", "NaN", "inf", "-inf", "1e12", "-1e12", "1e308", "-1e308", "1e400", "0", "-0",
                              "1e-300", "-5", "-300", "9999", "", " ", "abc", "1_0", "0x10", "1,5", "\x00", "é",
                              "true", "null", "[1]"])
NASTY_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-10 ** 20, 10 ** 20), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8), NASTY_TEXT, st.lists(st.integers(-3, 3), max_size=3),
    st.builds(dict), st.builds(lambda: {"x": 1}))   # fresh objects: st.just would share one that a later edit mutates
SCALES = st.sampled_from([0.0, -1.0, 1e-9, 1e-3, 0.5, 1.5, 10.0, 1e9, float("nan")])


def paths_of(node, prefix=()):
    """Every key path of a nested YAML document (dict keys and list indices)."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += paths_of(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += paths_of(v, prefix + (i,))
    return out


def parent_of(doc, path):
    node = doc
    for k in path[:-1]:
        node = node[k]
    return node


@st.composite
def mutated_document(draw, doc: dict) -> dict:
    """1-3 edits of a YAML document: replace a value, scale a number, delete a key, add an unknown key."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        paths = paths_of(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, key = parent_of(doc, path), path[-1]
        op = draw(st.sampled_from(["replace", "scale", "delete", "add"]))
        if op == "replace":
            parent[key] = draw(NASTY_VALUES)
        elif op == "scale" and isinstance(parent[key], (int, float)) and not isinstance(parent[key], bool):
            parent[key] = parent[key] * draw(SCALES)
        elif op == "delete":
            del parent[key]
        elif op == "add" and isinstance(parent[key], dict):
            parent[key][draw(st.sampled_from(["extra", "lower", "upper", "name", "seed", "log"]))] = draw(NASTY_VALUES)
    return doc
