"""ballscrew_rig.band_matrix against SciPy's own band routines (the external reference)."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
from ballscrew_rig.band_matrix import band_cholesky, upper_band


def _spd_band(n: int, kd: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    A = np.triu(np.tril(rng.standard_normal((n, n)), kd), -kd)
    A = A + A.T
    return A + np.eye(n) * (np.abs(A).sum(axis=1).max() + 1.0)     # diagonally dominant: SPD


@pytest.mark.parametrize("as_sparse", [False, True])
def test_upper_band_holds_the_matrix_and_factors_as_scipy(as_sparse):
    """The band storage puts A[i, j] at [kd + i - j, j] (scipy.linalg.solveh_banded solves with it
    to 1e-12 of the dense solve), its Cholesky factor equals scipy.linalg.cholesky_banded's to 1e-14
    relative, and a wider half-bandwidth asked for pads it with zeros."""
    A = _spd_band(40, 3)
    band = upper_band(sp.csr_matrix(A) if as_sparse else A)
    assert band.shape == (4, 40)
    b = np.arange(40.0)
    np.testing.assert_allclose(sla.solveh_banded(band, b), np.linalg.solve(A, b), rtol=1e-12)
    reference = sla.cholesky_banded(band)
    np.testing.assert_allclose(band_cholesky(band.copy(order="F")), reference, rtol=1e-14, atol=1e-14)
    wide = upper_band(A, 5)
    assert wide.shape == (6, 40) and not wide[:2].any()
    np.testing.assert_array_equal(wide[2:], band)


def test_a_band_too_narrow_or_a_matrix_not_positive_definite_is_refused():
    """A non-zero beyond the half-bandwidth asked for: ValueError naming both; an indefinite
    matrix: LinAlgError naming the leading minor (LAPACK's info)."""
    A = _spd_band(10, 3)
    with pytest.raises(ValueError, match="half-bandwidth 2 \\(up to 3\\)"):
        upper_band(A, 2)
    A[4, 4] = -50.0
    with pytest.raises(np.linalg.LinAlgError, match="leading minor 5"):
        band_cholesky(upper_band(A))
