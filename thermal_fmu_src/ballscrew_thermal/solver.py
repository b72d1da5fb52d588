"""Factorised symmetric positive definite solve for the implicit Euler matrix (MB + dt K).

The matrix is reordered by reverse Cuthill-McKee (done by the caller) and factorised once by a banded
Cholesky (LAPACK dpbtrf). The time loop substitutes on ``factor`` over its envelope from compiled
code (``kernel.envelope_solve`` in ``kernel.run_increments``, with ``envelope``); ``solve`` is the
plain SciPy dpbtrs call (the same solution to round-off).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lapack

from ballscrew_rig.band_matrix import band_cholesky, upper_band

from .kernel import envelope_start


class BandedCholesky:
    """Banded Cholesky factor of a sparse SPD matrix (already in a band-reducing order)."""

    def __init__(self, matrix: sp.spmatrix) -> None:
        band = upper_band(matrix)
        kd, n = band.shape[0] - 1, band.shape[1]
        self.factor = np.asfortranarray(band_cholesky(band))     # the layout dpbtrs and the compiled loop read
        start = envelope_start(self.factor)
        start.flags.writeable = False
        self.envelope = (self.factor, start)
        """(factor, first non-zero row of every column): the ``factor`` argument of ``run_increments``."""
        self.bandwidth = kd
        self.n = n
        self._dpbtrs = lapack.dpbtrs

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        x, info = self._dpbtrs(self.factor, rhs, lower=0)
        return x
