"""Symmetric band matrices in LAPACK's upper band storage and their Cholesky factor (``dpbtrf``),
for both models: the thermal model's implicit Euler matrix (reordered by reverse Cuthill-McKee) and
the mechanical model's condensed DOFs and condensed tangent."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg.lapack import dpbtrf


def upper_band(matrix, half_bandwidth: int | None = None) -> np.ndarray:
    """ab[kd + i - j, j] = A[i, j] for i <= j ((kd + 1, n), Fortran order) of a symmetric matrix
    (sparse or dense; its upper triangle is read), with kd its own half-bandwidth or
    ``half_bandwidth``. Raises ValueError for a non-zero of the upper triangle beyond that."""
    upper = sp.triu(sp.coo_matrix(matrix)).tocsr().tocoo()     # duplicates summed
    own = int(np.max(upper.col - upper.row, initial=0))
    kd = own if half_bandwidth is None else int(half_bandwidth)
    if own > kd:
        raise ValueError(f"matrix has non-zeros outside the band of half-bandwidth {kd} (up to {own})")
    ab = np.zeros((kd + 1, upper.shape[0]), order="F")
    ab[kd + upper.row - upper.col, upper.col] = upper.data
    return ab


def band_cholesky(band: np.ndarray) -> np.ndarray:
    """The upper Cholesky factor U (A = U^T U) of ``band`` (:func:`upper_band`, overwritten).

    Raises
    ------
    numpy.linalg.LinAlgError
        The matrix is not positive definite (LAPACK's ``info``: the leading minor that is not).
    """
    factor, info = dpbtrf(band, lower=0, overwrite_ab=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"band Cholesky: leading minor {info} not positive definite")
    return factor
