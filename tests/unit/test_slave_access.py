"""Access plans of the FMU slaves (ballscrew_slave.access) against the FMI semantics of a get/set call.

Oracle: the definition in the FMI 2.0 / 3.0 standards of fmiGet*/fmiSet* on a list of value
references, written out here per reference: the values in the order of the references (an array
reference: all its elements in order), and a set changes exactly the variables (elements) named,
the last value winning where a reference repeats. Exact equality (no arithmetic happens).
"""
from __future__ import annotations

import numpy as np
from ballscrew_slave.access import AccessPlan
from ballscrew_slave.rules import Entry
from ballscrew_slave.spec import VariableSpec
from hypothesis import given, settings
from hypothesis import strategies as st


class Store:
    """Two scalars and two arrays (sizes 3 and 5) behind specs, as an adapter keeps them."""

    def __init__(self) -> None:
        self.values = {"a": 1.5, "b": -2.0, "T": np.arange(3.0) + 10.0, "Q": np.arange(5.0) + 20.0}
        self.set_calls: list[str] = []
        self.specs = {name: self._spec(name) for name in self.values}
        entries, vr = {}, 0
        for name in ("a", "T", "b", "Q"):
            spec = self.specs[name]
            entries[vr] = Entry(spec)              # the whole variable (FMI 3 array / scalar)
            vr += 1
            for i in range(spec.size or 0):        # its FMI 2 elements
                entries[vr] = Entry(spec, i)
                vr += 1
        self.entries = entries

    def _spec(self, name: str) -> VariableSpec:
        size = None if np.ndim(self.values[name]) == 0 else len(self.values[name])

        def setter(value, name=name):
            self.set_calls.append(name)
            self.values[name] = value

        return VariableSpec(name, "Real", "input", "continuous", name, getter=lambda: self.values[name],
                            setter=setter, size=size)


def _walk_read(store: Store, vrs) -> list:
    out = []
    for vr in vrs:
        entry = store.entries[vr]
        value = np.asarray(store.values[entry.spec.name], dtype=float)
        out.extend(value.tolist() if entry.element is None and value.ndim else [float(value.flat[entry.element or 0])])
    return out


def _walk_write(store: Store, vrs, values) -> dict:
    expected = {k: np.array(v, dtype=float) for k, v in store.values.items()}
    position = 0
    for vr in vrs:
        entry = store.entries[vr]
        name = entry.spec.name
        if entry.spec.size is None:
            expected[name] = np.array(values[position])
            position += 1
        elif entry.element is None:
            expected[name] = np.array(values[position:position + entry.spec.size], dtype=float)
            position += entry.spec.size
        else:
            expected[name][entry.element] = values[position]
            position += 1
    return expected


references = st.lists(st.integers(0, 11), min_size=1, max_size=30)


@settings(max_examples=300, deadline=None)
@given(references)
def test_a_plan_reads_the_values_of_the_references_in_their_order(vrs):
    store = Store()
    plan = AccessPlan.of(store.entries, vrs)
    assert plan.count == len(_walk_read(store, vrs))
    assert plan.read(float) == _walk_read(store, vrs)


@settings(max_examples=300, deadline=None)
@given(references, st.randoms(use_true_random=False))
def test_a_plan_writes_exactly_the_referenced_variables(vrs, rnd):
    store = Store()
    plan = AccessPlan.of(store.entries, vrs)
    values = [rnd.uniform(-1e3, 1e3) for _ in range(plan.count)]
    expected = _walk_write(store, vrs, values)
    plan.write(values, float)
    for name, want in expected.items():
        np.testing.assert_array_equal(np.asarray(store.values[name], dtype=float), want)
    # only the variables named are set; an array once per call, however many of its elements
    named = {store.entries[vr].spec.name for vr in vrs}
    assert set(store.set_calls) == named
    assert all(store.set_calls.count(name) == 1 for name in named & {"T", "Q"})


def test_consecutive_elements_of_an_array_make_one_segment():
    """The FMI 2.0 master's coupling arrays: all elements of T then of Q, 2 segments, not 8."""
    store = Store()
    plan = AccessPlan.of(store.entries, [2, 3, 4, 7, 8, 9, 10, 11])
    assert len(plan.segments) == 2 and plan.count == 8
    # every element in order (an FMI 2.0 host moving whole arrays): the segments take the whole arrays
    assert all(seg.elements is None for seg in plan.segments)
    assert plan.read(float) == _walk_read(store, [2, 3, 4, 7, 8, 9, 10, 11])
    values = [float(v) for v in range(8)]
    expected = _walk_write(store, [2, 3, 4, 7, 8, 9, 10, 11], values)
    plan.write(values, float)
    for name in ("T", "Q"):
        np.testing.assert_array_equal(store.values[name], expected[name])
