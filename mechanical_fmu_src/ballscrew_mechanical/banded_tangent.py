"""The condensed tangent of a configuration as a bordered band matrix, and its Cholesky factor.

The retained DOFs of a configuration couple along the spindle and the nuts and, through each
ball, between a spindle element and a nut element in the same place: of the 256 x 256 condensed
tangent of the WZL rig 87 % of the entries are structural zeros. One or two DOFs couple with many
(the test nut's axial DOF, which the spacer spring and the external load act on): ordered last,
they form a border, and the others in reverse Cuthill-McKee order (``scipy.sparse.csgraph``) lie
within a half-bandwidth of 28-34 (111 with the border inside the band). LAPACK's band Cholesky of
the interior (``dpbtrf``) and the Schur complement of the border then cost a fraction of the dense
``dpotrf`` of the whole (benchmarks/README.md, "Mechanical solve at an exchange").

With A the interior (band), B its coupling to the border and C the border block:

    [A   B]   [U^T  0 ] [U  W  ]
    [B^T C] = [W^T  L ] [0  L^T],   A = U^T U,  U^T W = B,  L L^T = C - W^T W.

The layout is taken from the structure of the configuration (the non-zeros of its condensed
stiffness matrices and every ball's coupling of its retained DOFs), so a tangent of any ball state
fits it; :meth:`BandLayout.stiffness_parts` checks that a matrix has nothing outside it. The factor
differs from the dense one by round-off; the equilibrium is polished to round-off
(:func:`.equilibrium.solve_equilibrium`), so the solution is the same to about 1e-12 relative
(tests/unit/test_mechanical_banded_tangent.py).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.linalg.lapack import dpotrf, dpotrs, dtbtrs
from scipy.sparse.csgraph import reverse_cuthill_mckee

from ballscrew_rig.band_matrix import band_cholesky, upper_band

BORDER_DEGREE_FACTOR = 2.0
"""A DOF coupled with more than this many times the median number of DOFs goes to the border."""


@dataclass
class BandLayout:
    """The bordered band order of one configuration's retained DOFs.

    Attributes
    ----------
    order
        (R,) the retained DOF (index into ``cfg.R``) at each position: interior, then border.
    ball_positions
        (n, m) positions of each ball's retained DOFs (inverse of ``order`` at ``cfg.idx``).
    interior
        Number of interior DOFs n_a (positions 0 .. n_a - 1); the border is the rest.
    half_bandwidth
        kd: every structural non-zero (i, j) of the interior has |i - j| <= kd.
    """

    order: np.ndarray
    ball_positions: np.ndarray
    interior: int
    half_bandwidth: int
    _parts: dict = field(default_factory=dict, repr=False)

    @classmethod
    def of(cls, stiffness_matrices, ball_dofs: np.ndarray) -> BandLayout:
        """The layout of the pattern of ``stiffness_matrices`` (R x R, dense) and of the blocks
        ``ball_dofs[b] x ball_dofs[b]`` ((n, m) retained DOFs of each ball)."""
        n = stiffness_matrices[0].shape[0]
        pattern = np.zeros((n, n), dtype=bool)
        for K in stiffness_matrices:
            pattern |= K != 0
        m = ball_dofs.shape[1]
        pattern[np.repeat(ball_dofs, m, axis=1).ravel(), np.tile(ball_dofs, (1, m)).ravel()] = True
        pattern |= pattern.T
        degree = pattern.sum(axis=1)
        is_border = degree > BORDER_DEGREE_FACTOR * np.median(degree)
        inner = np.flatnonzero(~is_border)
        sub = pattern[np.ix_(inner, inner)]
        inner_order = inner[np.asarray(reverse_cuthill_mckee(sp.csr_matrix(sub), symmetric_mode=True))]
        order = np.concatenate([inner_order, np.flatnonzero(is_border)]).astype(np.int64)
        position = np.empty(n, dtype=np.int64)
        position[order] = np.arange(n)
        i, j = np.nonzero(pattern)
        both_inner = (position[i] < inner.size) & (position[j] < inner.size)
        kd = int(np.max(np.abs(position[i] - position[j])[both_inner], initial=0))
        return cls(order, np.ascontiguousarray(position[ball_dofs]), int(inner.size), kd)

    def stiffness_parts(self, stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Writable copies of ``stiffness`` (R x R) in this layout: the interior in LAPACK's upper
        band storage, band[kd + i - j, j] = K[order[i], order[j]] for i <= j < n_a ((kd + 1, n_a),
        Fortran order), and the border columns K[order, order[n_a:]] ((R, R - n_a), Fortran order).
        Made once per matrix (kept with the matrix it came from). Raises ValueError for a matrix
        with a non-zero in the interior outside the band."""
        entry = self._parts.get(id(stiffness))
        if entry is None or entry[0] is not stiffness:
            kd, na = self.half_bandwidth, self.interior
            permuted = stiffness[np.ix_(self.order, self.order)]
            inner = permuted[:na, :na]
            if np.any(np.tril(inner, -kd - 1) != 0):   # the upper triangle: checked by upper_band
                raise ValueError(f"stiffness matrix has non-zeros outside the band of half-bandwidth {kd}")
            entry = (stiffness, upper_band(inner, kd), np.asfortranarray(permuted[:, na:]))
            self._parts[id(stiffness)] = entry      # keeps the matrix alive: its id is not reused meanwhile
        return entry[1].copy(order="F"), entry[2].copy(order="F")


class BandedFactor:
    """Cholesky factor of a symmetric positive definite bordered band matrix (module docstring).

    Raises
    ------
    numpy.linalg.LinAlgError
        The matrix is not positive definite.
    """

    def __init__(self, band: np.ndarray, border: np.ndarray, layout: BandLayout) -> None:
        self.layout = layout
        na = layout.interior
        self._U = band_cholesky(band)
        self._W = None
        if border.shape[1]:
            self._W = _band_solve(self._U, border[:na], b"T")
            self._L, info = dpotrf(border[na:] - self._W.T @ self._W, lower=1, clean=0)
            if info != 0:
                raise np.linalg.LinAlgError(f"Schur complement of the border: leading minor {info} not positive definite")

    def step(self, rq: np.ndarray) -> np.ndarray:
        """The solution du of K_T du = ``rq`` (retained DOF order)."""
        order, na = self.layout.order, self.layout.interior
        r = rq[order]
        z = _band_solve(self._U, r[:na], b"T")
        if self._W is None:
            x = _band_solve(self._U, z, b"N")
        else:
            y, _ = dpotrs(self._L, r[na:] - self._W.T @ z, lower=1)
            x = np.concatenate([_band_solve(self._U, z - self._W @ y, b"N"), y])
        du = np.empty_like(x)
        du[order] = x
        return du


def _band_solve(U: np.ndarray, b: np.ndarray, trans: bytes) -> np.ndarray:
    """U x = b (``trans`` N) or U^T x = b (T) with U upper triangular in band storage."""
    x, info = dtbtrs(U, b if b.ndim == 2 else b[:, None], uplo=b"U", trans=trans)
    if info != 0:
        raise np.linalg.LinAlgError(f"band triangular solve: info {info}")
    return x if b.ndim == 2 else x[:, 0]


def band_layout(cfg) -> BandLayout:
    """The :class:`BandLayout` of a configuration (made once, kept on it)."""
    if cfg.band_layout is None:
        cfg.band_layout = BandLayout.of((cfg.S, cfg.S_spacer), cfg.idx)
    return cfg.band_layout
