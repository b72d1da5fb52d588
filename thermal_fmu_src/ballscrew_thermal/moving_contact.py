"""Compiled (numba) moving nut contact of the implicit Euler time loop (thesis §4.2.3): the time-mean
overlap of every nut with every spindle segment over an increment, the PIN means it reads, the
explicit nut-screw conduction and heat it adds, and the spreading of that flux onto the nodes;
with the PIN operator's CSR row helpers that :mod:`ballscrew_thermal.kernel` shares.

Compiled with ``cache=True`` into the per-user cache of :mod:`ballscrew_thermal.compile_cache`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import compile_cache  # noqa: F401 - registers the per-user cache locator before the decorators run


@njit(cache=True, nogil=True)
def row_dot(indptr, indices, data, x, r) -> float:
    """(A x)_r for a CSR matrix A."""
    s = 0.0
    for p in range(indptr[r], indptr[r + 1]):
        s += data[p] * x[indices[p]]
    return s


@njit(cache=True, nogil=True)
def row_scatter(indptr, indices, data, r, value, y) -> None:
    """y += A[r]^T value for a CSR matrix A."""
    for p in range(indptr[r], indptr[r + 1]):
        y[indices[p]] += data[p] * value


@njit(cache=True, nogil=True)
def _ramp_sq(x: float) -> float:
    """max(x, 0)^2 / 2 (antiderivative of the ramp max(x, 0))."""
    r = max(x, 0.0)
    return 0.5 * (r * r)


@njit(cache=True, nogil=True)
def _box_overlap(p: float, a: float, h: float, half: float) -> float:
    """Overlap length of the nut [p - half, p + half] with the segment [a, a + h]."""
    return max(min(p + half, a + h) - max(p - half, a), 0.0)


# over 60 lines: one compiled loop nest (nuts, segments, samples) sharing each edge's ramps between segments
@njit(cache=True, nogil=True)
def nut_overlap(path, offset, half, z0, h_seg, out, window, ramps) -> None:
    """Time-mean overlap [m] of every nut with every spindle segment over one increment.

    The overlap of a nut of half length L/2 centred at p with the segment [a_k, a_k+1] is a
    trapezoid in p, the sum of four ramps s_c max(p - c, 0) with corners c = a_k - L/2 (+),
    a_k+1 - L/2 (-), a_k + L/2 (-), a_k+1 + L/2 (+). On each sub-interval of ``path`` the nut moves at
    constant speed and the overlap is averaged exactly over the positions swept, (F(p_b) - F(p_a)) /
    (p_b - p_a) with F the same sum of max(p - c, 0)^2 / 2; a sub-interval without motion
    (|dp| <= 1e-10 m) takes the overlap at its midpoint. Adjacent segments share two corners, so
    the ramps are evaluated once per edge. For every nut the overlaps sum to the nut length: the heat
    put into the spindle is exactly the source's, whatever the segment partition. A single sample
    (``path.size == 1``) is the nut at rest.

    Parameters
    ----------
    path
        (S + 1,) test-nut centre at equally spaced times of the increment [m].
    offset, half
        (nuts,) centre offset from the test nut and half length of every nut [m].
    z0, h_seg
        Start of the first segment and the (equal) segment length [m].
    out
        (nuts, segments) output, written in the window of each nut (the rest is left as it was).
    window
        (nuts, 2) output: first and last + 1 segment index written for each nut.
    ramps
        (4, S + 1) scratch.
    """
    n_seg = out.shape[1]
    n_sub = path.size - 1
    lo, hi = path[0], path[0]
    for s in range(1, path.size):
        lo, hi = min(lo, path[s]), max(hi, path[s])
    for j in range(offset.size):
        c, hj = offset[j], half[j]
        k_lo = max(math.floor((lo + c - hj - z0) / h_seg) - 1, 0)
        k_hi = min(math.floor((hi + c + hj - z0) / h_seg) + 2, n_seg)
        window[j, 0], window[j, 1] = k_lo, max(k_lo, k_hi)
        if n_sub == 0:
            for k in range(k_lo, k_hi):
                out[j, k] = _box_overlap(path[0] + c, z0 + k * h_seg, h_seg, hj)
            continue
        left_up, left_down, right_up, right_down = ramps[0], ramps[1], ramps[2], ramps[3]
        a = z0 + k_lo * h_seg
        for s in range(path.size):
            left_up[s] = _ramp_sq(path[s] + c - (a - hj))
            left_down[s] = _ramp_sq(path[s] + c - (a + hj))
        for k in range(k_lo, k_hi):
            b = z0 + (k + 1) * h_seg
            total, f_prev, p_prev = 0.0, 0.0, 0.0
            for s in range(path.size):
                p = path[s] + c
                right_up[s] = _ramp_sq(p - (b - hj))
                right_down[s] = _ramp_sq(p - (b + hj))
                f = left_up[s] - right_up[s] - left_down[s] + right_down[s]
                if s > 0:
                    dp = p - p_prev
                    if abs(dp) > 1e-10:
                        total += (f - f_prev) / dp
                    else:
                        total += _box_overlap(0.5 * (p + p_prev), a, h_seg, hj)
                f_prev, p_prev = f, p
            out[j, k] = max(total / n_sub, 0.0)
            left_up, right_up = right_up, left_up
            left_down, right_down = right_down, left_down
            a = b


@njit(cache=True, nogil=True)
def mean_overlap(paths, offset, half, z0, h_seg, n_seg) -> np.ndarray:
    """(B, nuts, segments) time-mean overlaps [m] of B increments (see :func:`nut_overlap`)."""
    out = np.zeros((paths.shape[0], offset.size, n_seg))
    window = np.empty((offset.size, 2), dtype=np.int64)
    ramps = np.empty((4, paths.shape[1]))
    for b in range(paths.shape[0]):
        nut_overlap(paths[b], offset, half, z0, h_seg, out[b], window, ramps)
    return out


@njit(cache=True, nogil=True)
def _seen(window, j, r) -> bool:
    """Segment r lies in the window of a nut before nut j."""
    for i in range(j):
        if window[i, 0] <= r < window[i, 1]:
            return True
    return False


@njit(cache=True, nogil=True)
def moving_pin_means(indptr, indices, data, T, window, n_seg, pm) -> None:
    """pm = P T for the PINs the moving contact touches: the segments in the nuts' windows (each
    once: the windows of neighbouring nuts overlap) and the nut bores (the other PINs carry no
    explicit flux)."""
    for j in range(window.shape[0]):
        for r in range(window[j, 0], window[j, 1]):
            if not _seen(window, j, r):
                pm[r] = row_dot(indptr, indices, data, T, r)
        pm[n_seg + j] = row_dot(indptr, indices, data, T, n_seg + j)


@njit(cache=True, nogil=True)
def spread_moving_flux(indptr, indices, data, window, n_seg, flux, rhs) -> None:
    """rhs += P^T flux over the PINs of :func:`moving_pin_means`, and flux back to zero: nut by
    nut, each segment at its first window (its flux is zero after it: spreading it again added
    zeros), so every rhs entry gets its terms in the same order."""
    for j in range(window.shape[0]):
        for r in range(window[j, 0], window[j, 1]):
            if not _seen(window, j, r):
                row_scatter(indptr, indices, data, r, flux[r], rhs)
                flux[r] = 0.0
        row_scatter(indptr, indices, data, n_seg + j, flux[n_seg + j], rhs)
        flux[n_seg + j] = 0.0


@njit(cache=True, nogil=True)
def moving_contact_flux(pm, overlap, window, g_per_m, share_per_m, dt, heat_J, n_seg, flux) -> None:
    """flux += the explicit nut-screw conduction and the spindle half of the nut-screw heat [J].

    Segment k gets sum_j g_jk (T_nut_j - T_k) + overlap_jk share_j heat_J, nut j gets
    sum_k g_jk (T_k - T_nut_j), with g_jk = overlap_jk G_j dt (equal and opposite: energy is
    conserved). ``overlap`` is read only (the time loop keeps it for the next increment on the same
    path).
    """
    for j in range(window.shape[0]):
        t_nut, g_dt, heat = pm[n_seg + j], g_per_m[j] * dt, heat_J * share_per_m[j]
        into_nut = 0.0
        for k in range(window[j, 0], window[j, 1]):
            o = overlap[j, k]
            q = (o * g_dt) * (t_nut - pm[k])
            flux[k] += q + o * heat
            into_nut -= q
        flux[n_seg + j] += into_nut
