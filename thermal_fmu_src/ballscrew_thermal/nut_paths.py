"""The test nut's paths over the increments of a run, kept as the distinct paths and an index.

An operating cycle repeats: the 1800 increments of 3 h at 500 rpm on the 6 s grid have 91 distinct
nut paths, the 2700 at 1000 rpm on the 4 s grid 112. The time-mean overlap of the nuts with the
spindle segments (:func:`ballscrew_thermal.moving_contact.nut_overlap`) depends only on the path and
the rig's geometry, and was about a sixth of every increment of the time loop; the loop computes it
once per distinct path (:func:`ballscrew_thermal.kernel.run_blocks`) and reuses it, with the same
bits (the same function of the same numbers).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NutPaths:
    """The test-nut centre at S + 1 equally spaced times of each of B increments.

    Attributes
    ----------
    table
        (U, S + 1) the distinct paths [m], C-contiguous float64.
    ids
        (B,) int64: row of ``table`` of each increment.
    """

    table: np.ndarray
    ids: np.ndarray

    @classmethod
    def of(cls, path: np.ndarray) -> NutPaths:
        """The paths ``path`` (B, S + 1) [m]; rows are the same path when their bytes are equal
        (so that -0.0 and 0.0, which the overlap treats alike anyway, stay apart)."""
        path = np.ascontiguousarray(path, dtype=float)
        if path.shape[0] == 0:
            return cls(path, np.empty(0, dtype=np.int64))
        rows = path.view(np.dtype((np.void, path.dtype.itemsize * path.shape[1]))).ravel()
        _, first, ids = np.unique(rows, return_index=True, return_inverse=True)
        return cls(np.ascontiguousarray(path[first]), ids.astype(np.int64).ravel())

    @classmethod
    def at_rest(cls, position_m: float, increments: int) -> NutPaths:
        """``increments`` increments with the nut at rest at ``position_m`` [m] (one sample, S = 0)."""
        return cls(np.array([[float(position_m)]]), np.zeros(increments, dtype=np.int64))

    @property
    def rows(self) -> np.ndarray:
        """(B, S + 1) the path of every increment [m] (a new array)."""
        return self.table[self.ids]

    def __getitem__(self, window: slice) -> NutPaths:
        """The paths of the increments ``window`` (a slice; the table is shared)."""
        return NutPaths(self.table, self.ids[window])

    def __len__(self) -> int:
        return self.ids.size
