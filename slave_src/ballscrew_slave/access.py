"""A get or set of a list of value references as a plan made once per list.

A host repeats the same lists every step (an FMI 2.0 master moves a coupling array as hundreds of
element references: 723 temperatures, 56 torques and 1008 ball values per exchange of the WZL
rig). Walking the list per call cost about 1 us per reference in Python; the plan groups the
consecutive elements of one array spec into one indexed segment, so a call costs one NumPy
operation per segment. The values read and written are those of the walk, in the same order
(:class:`AccessPlan`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .spec import VariableSpec

MAX_PLANS = 256
"""Plans a slave keeps (a host calling with ever new lists gets them made afresh, never unbounded)."""


@dataclass(frozen=True)
class Segment:
    """Consecutive references of one call to one spec: the whole spec (``elements`` None: a scalar or
    a whole array) or elements of an array spec, at positions ``start:stop`` of the call's values."""

    spec: VariableSpec
    elements: np.ndarray | None
    start: int
    stop: int


@dataclass(frozen=True)
class AccessPlan:
    """The segments of a list of value references, the number of values they carry, and whether
    one of them is a fixed-variability variable (settable only before initialisation)."""

    segments: tuple[Segment, ...]
    count: int
    fixed: bool

    @classmethod
    def of(cls, entries: dict, vrs) -> AccessPlan:
        """The plan of ``vrs``, each a key of ``entries`` (value reference -> ``rules.Entry``)."""
        items = [entries[vr] for vr in vrs]
        segments: list[Segment] = []
        position = i = 0
        while i < len(items):
            spec = items[i].spec
            if items[i].element is None:
                segments.append(Segment(spec, None, position, position + items[i].count))
                position, i = position + items[i].count, i + 1
                continue
            j = i
            while j < len(items) and items[j].spec is spec and items[j].element is not None:
                j += 1
            elements = np.array([item.element for item in items[i:j]], dtype=np.intp)
            if elements.size == spec.size and np.array_equal(elements, np.arange(spec.size)):
                elements = None  # every element in order (an FMI 2 host moving a whole array): as one
            segments.append(Segment(spec, elements, position, position + j - i))
            position, i = position + j - i, j
        return cls(tuple(segments), position, any(s.spec.variability == "fixed" for s in segments))

    def read(self, convert) -> list:
        """The values, in the references' order (an array spec's getter called once per call);
        ``convert`` the kind's Python type for scalars (arrays are Real: floats)."""
        arrays: dict[int, np.ndarray] = {}
        out: list = []
        for seg in self.segments:
            spec = seg.spec
            if spec.size is None:
                out.append(convert(spec.getter()))
                continue
            values = arrays.get(id(spec))
            if values is None:
                values = arrays[id(spec)] = np.asarray(spec.getter(), dtype=float)
            out.extend((values if seg.elements is None else values[seg.elements]).tolist())
        return out

    def read_into(self, out: np.ndarray) -> None:
        """:meth:`read` of Real variables into ``out`` (``count`` float64 values)."""
        arrays: dict[int, np.ndarray] = {}
        for seg in self.segments:
            spec = seg.spec
            if spec.size is None:
                out[seg.start] = spec.getter()
                continue
            values = arrays.get(id(spec))
            if values is None:
                values = arrays[id(spec)] = np.asarray(spec.getter(), dtype=float)
            out[seg.start:seg.stop] = values if seg.elements is None else values[seg.elements]

    def write(self, values, convert) -> None:
        """Set the values: scalars at once in order; each array spec once, after the scalars, with
        its elements not in the call taken from its getter."""
        pending: dict[int, tuple[VariableSpec, np.ndarray]] = {}
        reals = None  # the call's values as one array, converted once (its parts: views of it, held by no one else)
        for seg in self.segments:
            spec = seg.spec
            if spec.size is None:
                spec.setter(convert(values[seg.start]))
                continue
            if reals is None:
                reals = np.array(values, dtype=float)
            if seg.elements is None:
                pending[id(spec)] = (spec, reals[seg.start:seg.stop])
            else:
                if id(spec) not in pending:
                    pending[id(spec)] = (spec, np.array(spec.getter(), dtype=float))
                pending[id(spec)][1][seg.elements] = reals[seg.start:seg.stop]
        for spec, array in pending.values():
            spec.setter(array)
