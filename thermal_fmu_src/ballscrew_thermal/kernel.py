"""Compiled (numba) kernels of the implicit Euler time loop.

One call of :func:`run_increments` advances the temperatures over a run of increments of equal
length: per increment the PIN means, the explicit moving-contact flux, the right-hand side and the
banded Cholesky substitution; nothing is allocated and no Python runs between increments.

The substitution (:func:`envelope_solve`) runs on the LAPACK ``dpbtrf`` factor (``uplo='U'``,
``ab[kd + i - j, j] = U[i, j]``, Fortran order) over its envelope only: column j of U is zero above
its first structural non-zero (Cholesky fills in only below it, George and Liu 1981, ch. 4), and
after the reverse Cuthill-McKee order the envelope holds about 9 of the 52 band entries per
column of the thermal matrix. The operations are those of ``dpbtrs`` (``dtbsv`` transposed, then
not transposed) without the zeros, in order: t = b_i, t -= U_ji y_j for ascending j of the
column's envelope, y_i = t / U_ii; then, i descending, x_i = y_i / U_ii and y_j -= U_ji x_i over
the column's envelope. The result agrees with ``dpbtrs`` to round-off (about 6e-16 relative per
solve), not bit for bit: OpenBLAS' ``ddot`` sums in blocks of 16 with fused multiply-adds; it is
bit for bit the netlib reference ``dtbsv``. Plain IEEE arithmetic in a fixed order (no fastmath),
so it does not depend on the BLAS build or its CPU kernels, as ``dpbtrs`` does.

All functions are compiled with ``cache=True`` into the per-user cache of
:mod:`ballscrew_thermal.compile_cache`; fixed argument types (float64, int64 CSR indices, the
factor in Fortran order) make one specialisation serve every call.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from . import compile_cache  # noqa: F401 - registers the per-user cache locator before the decorators run
from .convection import FIRST_FORCED_CODE, h_case, h_gap
from .moving_contact import (
    moving_contact_flux,
    moving_pin_means,
    nut_overlap,
    row_dot,
    row_scatter,
    spread_moving_flux,
)


@njit(cache=True, nogil=True)
def envelope_start(ab: np.ndarray) -> np.ndarray:
    """(n,) int64: the row of the first non-zero of every column of U in the upper band factor
    ``ab`` ((kd + 1, n), ``ab[kd + i - j, j] = U[i, j]``), the diagonal's row for a diagonal column."""
    kd, n = ab.shape[0] - 1, ab.shape[1]
    start = np.empty(n, dtype=np.int64)
    for j in range(n):
        i = max(0, j - kd)
        while i < j and ab[kd + i - j, j] == 0.0:
            i += 1
        start[j] = i
    return start


@njit(cache=True, nogil=True)
def envelope_solve(ab: np.ndarray, start: np.ndarray, b: np.ndarray) -> None:
    """Solve U^T U x = b in place (b, (n,) contiguous, becomes x) with the upper band factor ``ab``
    of LAPACK dpbtrf over the envelope ``start`` (:func:`envelope_start`); see the module notes."""
    kd, n = ab.shape[0] - 1, ab.shape[1]
    for i in range(n):                       # U^T y = b, row by row (a dot over column i of U)
        t = b[i]
        for j in range(start[i], i):
            t -= ab[kd + j - i, i] * b[j]
        b[i] = t / ab[kd, i]
    for i in range(n - 1, -1, -1):           # U x = y, column by column (an axpy over column i)
        x = b[i] / ab[kd, i]
        b[i] = x
        for j in range(start[i], i):
            b[j] -= ab[kd + j - i, i] * x


@njit(cache=True, nogil=True)
def banded_solve(ab: np.ndarray, b: np.ndarray) -> None:
    """Solve U^T U x = b in place (b, (n,) contiguous, becomes x) with the upper band factor ``ab``
    ((kd + 1, n), Fortran order) of LAPACK dpbtrf, as the time loop does (:func:`envelope_solve`)."""
    envelope_solve(ab, envelope_start(ab), b)


@njit(cache=True, nogil=True)
def repeat_banded_solve(ab: np.ndarray, b: np.ndarray, out: np.ndarray, count: int) -> None:
    """``count`` solves of b into ``out`` exactly as in :func:`run_increments` (copy of b, the
    envelope substitution), in one compiled call: for timing one solve of the time loop without
    Python dispatch."""
    start = envelope_start(ab)
    for _ in range(count):
        _copy(b, out)
        envelope_solve(ab, start, out)


@njit(cache=True, nogil=True)
def _fill(x, value) -> None:
    """x[:] = value (an explicit loop: array expressions cost seconds of compile time)."""
    for i in range(x.size):
        x[i] = value


@njit(cache=True, nogil=True)
def _copy(src, dst) -> None:
    """dst[:] = src."""
    for i in range(src.size):
        dst[i] = src[i]


@njit(cache=True, nogil=True)
def _csr_rmatvec_add(indptr, indices, data, x, y) -> None:
    """y += A^T x for a CSR matrix A, scattered row by row (for each y_i the terms are added in row
    order, as a CSR product with A^T would add them)."""
    for r in range(x.size):
        xr = x[r]
        for p in range(indptr[r], indptr[r + 1]):
            y[indices[p]] += data[p] * xr


@njit(cache=True, nogil=True, fastmath={"reassoc", "nsz"})
def _dot(x, y) -> float:
    """sum(x * y), reassociated (vectorised) by the compiler: for the energy accounts only."""
    s = 0.0
    for i in range(x.size):
        s += x[i] * y[i]
    return s


@njit(cache=True, nogil=True)
def _convection_correction(speed_power, moving, kind, conv, dh) -> None:
    """dh = (h - h_ref) A [W/K] of every surface in one increment.

    h is the mean over the speed samples r of: h_still at rest, else max(h_coef v_r^e, h_move_free,
    h_still) (forced part following the speed, free part from the last refresh); ``kind`` maps a
    surface to its column of ``speed_power`` (R, kinds) = v^e and ``moving`` (R, kinds) = v > 0.
    ``conv`` (5, surfaces) holds :data:`CONVECTION_ROWS`.
    """
    h_still, h_move_free, h_coef, h_ref, area = conv[0], conv[1], conv[2], conv[3], conv[4]
    n_samples = speed_power.shape[0]
    for i in range(kind.size):
        c = kind[i]
        total = 0.0
        for r in range(n_samples):
            if moving[r, c]:
                total += max(max(h_coef[i] * speed_power[r, c], h_move_free[i]), h_still[i])
            else:
                total += h_still[i]
        dh[i] = (total / n_samples - h_ref[i]) * area[i]


@njit(cache=True, nogil=True)
def _same_speeds(speed_power, moving, k) -> bool:
    """Increment k has the speed samples of increment k - 1 (same convection correction)."""
    for r in range(speed_power.shape[1]):
        for c in range(speed_power.shape[2]):
            if speed_power[k, r, c] != speed_power[k - 1, r, c] or moving[k, r, c] != moving[k - 1, r, c]:
                return False
    return True


CONVECTION_ROWS = ("h_still", "h_move_free", "h_coef", "h_ref", "area")
"""Rows of the ``conv`` argument of :func:`run_increments` (all (surfaces,) [W/m^2K], area [m^2])."""
NODE_ROWS = ("capacity", "fixed_source", "loose_source", "nut_source", "base_source", "conv_ref", "ground")
"""Rows of the ``nodes`` argument of :func:`run_increments` (all (n,), in the solver's node order)."""
INCREMENT_COLUMNS = ("dt", "fixed_heat", "loose_heat", "nut_heat_half")
"""Columns of the ``inc`` argument of :func:`run_increments`."""
NUT_ROWS = ("offset", "half_length", "conductance_per_m", "heat_share_per_m")
"""Rows of the ``nuts`` argument of :func:`run_increments` (all (nuts,))."""


@njit(cache=True, nogil=True)
def new_overlap_cache(slots: int, nuts: int, n_seg: int):
    """The ``overlaps`` argument of :func:`run_increments` with ``slots`` (>= 1) empty slots."""
    slots = max(slots, 1)
    tags = np.empty(slots, dtype=np.int64)
    for i in range(slots):
        tags[i] = -1
    return np.empty((slots, nuts, n_seg)), np.empty((slots, nuts, 2), dtype=np.int64), tags


# over 60 lines: the whole increment in one compiled body, so that no Python runs between increments
@njit(cache=True, nogil=True)
def run_increments(factor, T, ambient, nodes, operators, inc, speed_power, moving, conv_kind, conv, paths, nuts,
                   seg_grid, n_seg, overlaps, losses, record_at, records) -> None:
    """Advance len(inc) implicit Euler increments of equal length dt (one factor), T in place.

    Per increment k (dt and heats Q from ``inc[k]``; P the PIN operator, W the convection-surface
    weights)::

        d = W^T dh, dh = (h - h_ref) A                      convection correction [W/K per node]
                                                               (_convection_correction)
        s = dt (Q_fix f + Q_loose l + Q_ns/2 u + base + d T_amb)
        rhs = (MB - dt d) T + s + P^T m(P T)                m: moving nut-screw contact, see
        T <- (MB + dt K)^-1 rhs  (envelope_solve)              moving_contact_flux

    and the increment's convective and sink losses [W] (the same discrete fluxes as in the
    equations, so the energy balance closes to round-off) go to ``losses[k]``.

    Parameters
    ----------
    factor, T, ambient
        (ab, start): dpbtrf band factor of MB + dt K and its envelope (see :func:`envelope_solve`);
        (n,) temperatures [K], advanced in place; air and ground temperature [K].
    nodes
        (7, n) node vectors named by :data:`NODE_ROWS`: MB [J/K], unit source distributions of the
        fixed and loose bearings and the nut bores [1], constant sources [W] (reference
        convection and sink to the ambient, frozen gap fluxes), reference convection and sink
        conductances [W/K].
    operators
        CSR arrays (indptr, indices, data) of P (pins x n) and W (surfaces x n). The first ``n_seg``
        PINs are the spindle segments, the next ``nuts`` the nut bores.
    inc
        (B, 4) per-increment scalars named by :data:`INCREMENT_COLUMNS` [s, W, W, W].
    speed_power, moving
        (B, R, kinds) surface speed ** forced exponent and surface speed > 0 for the R speed
        samples of each increment and every kind of surface (speed scale, exponent).
    conv_kind, conv
        (surfaces,) kind of every convection surface; (5, surfaces) coefficients named by
        :data:`CONVECTION_ROWS` (the last refresh's free parts).
    paths
        (ids, table): (B,) int64 row of ``table`` (U, S + 1) with the test-nut centre at equally
        spaced times of each increment [m] (see :func:`.moving_contact.nut_overlap`,
        :class:`ballscrew_thermal.nut_paths.NutPaths`).
    nuts
        (4, nuts) named by :data:`NUT_ROWS`: offset and half length [m], nut-screw conductance per
        metre of overlap [W/(K m)], heat share per metre of nut [1/m].
    seg_grid, n_seg
        (2,) start of the first segment and segment length [m]; number of spindle segments.
    overlaps
        (values, windows, tags): the overlaps of the paths met so far, kept across calls
        (:func:`new_overlap_cache`): path u is in slot u mod C, values (C, nuts, segments) [m] and
        windows (C, nuts, 2) as :func:`.moving_contact.nut_overlap` writes them, tags (C,) the path
        in each slot (-1: none). A slot is computed when its path is not the one in it: the same
        numbers as computing every increment's overlap.
    losses
        (B, 2) output: convective and sink loss [W] of each increment.
    record_at, records
        (B,) int64: after increment k, if record_at[k] >= 0, T is copied into row record_at[k] of
        ``records`` (R, n) (the record points of ``ThermalModel.simulate``, so that recording does not
        split the run into calls).
    """
    p_ptr, p_idx, p_val, w_ptr, w_idx, w_val = operators
    cap, fix, loose, nut, base, conv_ref, ground = nodes[0], nodes[1], nodes[2], nodes[3], nodes[4], nodes[5], nodes[6]
    offset, half, g_per_m, share_per_m = nuts[0], nuts[1], nuts[2], nuts[3]
    ab, start = factor
    path_ids, path_table = paths
    slot_values, slot_windows, slot_tags = overlaps
    n, n_pins, n_slots = T.size, p_ptr.size - 1, slot_tags.size
    pm, flux = np.empty(n_pins), np.zeros(n_pins)
    d = np.zeros(n)
    dh = np.empty(conv_kind.size)
    ramps = np.empty((4, path_table.shape[1]))
    ones = np.empty(n)
    _fill(ones, 1.0)
    conv_ref_sum, ground_sum = _dot(conv_ref, ones), _dot(ground, ones)
    d_sum = 0.0
    for k in range(inc.shape[0]):
        dt, q_fix, q_loose, q_nut = inc[k, 0], inc[k, 1], inc[k, 2], inc[k, 3]
        # d depends only on the speed samples (the coefficients are fixed within the call): kept
        # while they repeat (cruise, dwell)
        if k == 0 or not _same_speeds(speed_power, moving, k):
            _convection_correction(speed_power[k], moving[k], conv_kind, conv, dh)
            for p in range(w_idx.size):      # d is zero off W's pattern (set once above)
                d[w_idx[p]] = 0.0
            _csr_rmatvec_add(w_ptr, w_idx, w_val, dh, d)
            d_sum = _dot(d, ones)
        u = path_ids[k]
        slot = u % n_slots
        overlap, window = slot_values[slot], slot_windows[slot]
        if slot_tags[slot] != u:
            nut_overlap(path_table[u], offset, half, seg_grid[0], seg_grid[1], overlap, window, ramps)
            slot_tags[slot] = u
        moving_pin_means(p_ptr, p_idx, p_val, T, window, n_seg, pm)
        moving_contact_flux(pm, overlap, window, g_per_m, share_per_m, dt, dt * q_nut, n_seg, flux)
        explicit_conv = _dot(d, T) - ambient * d_sum
        # the right-hand side overwrites T (T_old is not needed after it), then the solve in place
        for i in range(n):
            s = q_fix * fix[i]
            s += q_loose * loose[i]
            s += q_nut * nut[i]
            s += base[i]
            s += d[i] * ambient
            T[i] = (cap[i] - dt * d[i]) * T[i] + s * dt
        spread_moving_flux(p_ptr, p_idx, p_val, window, n_seg, flux, T)
        envelope_solve(ab, start, T)
        losses[k, 0] = _dot(conv_ref, T) + explicit_conv - ambient * conv_ref_sum
        losses[k, 1] = _dot(ground, T) - ambient * ground_sum
        if record_at[k] >= 0:
            _copy(T, records[record_at[k]])


# --- convection refresh (the correlations of ballscrew_thermal.convection at the current temperatures)
@njit(cache=True, nogil=True)
def refresh_convection(T, ambient, operators, cases, lengths, gaps, gap_base, table, h_still, h_move_free, h_coef,
                       gap_lag, gap_flux) -> None:
    """The convection refresh at the temperatures T, in place (the lagged coefficients of
    ``ThermalState``).

    Per surface i (W T its mean temperature): h_still = h(still case); a forced moving case gives
    h_coef = h(moving case at unit speed), h_move_free = 0, a free one h_coef = 0, h_move_free =
    h(moving case). Per gap g (PIN rows gap_base + 2 g, + 1 of P): gap_lag = h_gap A - G_ref and
    gap_flux = P^T f with the frozen flux f = -+ gap_lag (T_a - T_b) on the two sides.

    Parameters
    ----------
    operators
        CSR arrays of P and W as for :func:`run_increments`.
    cases, lengths
        (2, surfaces) codes (:data:`ballscrew_thermal.convection.CASE_CODES`) and characteristic
        lengths [m] of the still (row 0) and moving (row 1) case.
    gaps
        (3, gaps) width [m], area [m^2], reference conductance [W/K].
    table
        Air table of :func:`ballscrew_thermal.air.air_property_rows`.
    """
    p_ptr, p_idx, p_val, w_ptr, w_idx, w_val = operators
    air = np.empty(4)
    for i in range(cases.shape[1]):
        ts = row_dot(w_ptr, w_idx, w_val, T, i)
        h_still[i] = h_case(cases[0, i], lengths[0, i], 0.0, ts, ambient, table, air)
        c = cases[1, i]
        if c >= FIRST_FORCED_CODE:
            h_coef[i] = h_case(c, lengths[1, i], 1.0, ts, ambient, table, air)
            h_move_free[i] = 0.0
        else:
            h_coef[i] = 0.0
            h_move_free[i] = h_case(c, lengths[1, i], 0.0, ts, ambient, table, air)
    _fill(gap_flux, 0.0)
    for g in range(gaps.shape[1]):
        ra, rb = gap_base + 2 * g, gap_base + 2 * g + 1
        ta, tb = row_dot(p_ptr, p_idx, p_val, T, ra), row_dot(p_ptr, p_idx, p_val, T, rb)
        gap_lag[g] = h_gap(gaps[0, g], max(ta, tb), min(ta, tb), table, air) * gaps[1, g] - gaps[2, g]
        fg = gap_lag[g] * (ta - tb)
        row_scatter(p_ptr, p_idx, p_val, ra, -fg, gap_flux)
        row_scatter(p_ptr, p_idx, p_val, rb, fg, gap_flux)


# --- the blocks between convection refreshes (ThermalStepper.run on a run of equal increments)
_BASE_ROW = NODE_ROWS.index("base_source")


@njit(cache=True, nogil=True)
def _block_length(dts, k, x) -> int:
    """Number of increments from k whose cumulative length (summed from k on) is <= x [s], at least 1."""
    c, m = 0.0, 0
    while k + m < dts.size and c + dts[k + m] <= x:
        c += dts[k + m]
        m += 1
    return max(m, 1)


# over 60 lines: the argument groups unpacked, then the block loop itself (about 25 lines)
@njit(cache=True, nogil=True)
def run_blocks(factor, T, ambient, clock, settings, model, sched, lagged, out) -> None:
    """Advance the increments of ``sched`` (all of one length) in blocks between convection refreshes,
    each block one :func:`run_increments` call, T in place.

    Before a block, if the time since the last refresh is at least the interval (less 1e-9 s), the
    coefficients are refreshed at the current temperatures (:func:`refresh_convection`); the block
    then takes the increments that end within the interval since that refresh (plus 1e-9 of the
    model's increment), at least one.

    Parameters
    ----------
    factor, T, ambient
        As for :func:`run_increments`.
    clock
        (2,) model time and time of the last refresh [s], advanced in place (a refresh time of
        -inf refreshes before the first block).
    settings
        (refresh interval, the model's time increment) [s].
    model
        (nodes, operators, conv_kind, h_ref, area, nuts, seg_grid, n_seg, base_ref, cases, lengths, gaps,
        gap_base, table): ``nodes`` as for :func:`run_increments` (its base-source row is rewritten
        per block: ``base_ref`` ambient + gap_flux, ``base_ref`` the reference convection and sink
        conductances per node [W/K]); h_ref and area the fixed rows of ``conv``; the rest as for
        :func:`run_increments` and :func:`refresh_convection`.
    sched
        (inc, speed_power, moving, path ids, path table) of the increments, as for
        :func:`run_increments` (one overlap cache of min(U, B) slots serves all blocks).
    lagged
        (h_still, h_move_free, h_coef, gap_lag, gap_flux): the state's lagged coefficients, refreshed
        in place.
    out
        (losses, record_at, records) as for :func:`run_increments`.
    """
    nodes, operators, conv_kind, h_ref, area, nuts, seg_grid, n_seg = model[:8]
    base_ref, cases, lengths, gaps, gap_base, table = model[8:]
    inc, speed_power, moving, path_ids, path_table = sched
    h_still, h_move_free, h_coef, gap_lag, gap_flux = lagged
    losses, record_at, records = out
    interval, h = settings
    conv = np.empty((5, conv_kind.size))
    overlaps = new_overlap_cache(min(path_table.shape[0], inc.shape[0]), nuts.shape[1], n_seg)
    _copy(h_ref, conv[3])
    _copy(area, conv[4])
    dts = inc[:, 0]
    k = 0
    while k < dts.size:
        if clock[0] - clock[1] >= interval - 1e-9:
            refresh_convection(T, ambient, operators, cases, lengths, gaps, gap_base, table, h_still, h_move_free,
                               h_coef, gap_lag, gap_flux)
            clock[1] = clock[0]
        m = _block_length(dts, k, interval - (clock[0] - clock[1]) + 1e-9 * h)
        _copy(h_still, conv[0])
        _copy(h_move_free, conv[1])
        _copy(h_coef, conv[2])
        for i in range(T.size):
            nodes[_BASE_ROW, i] = base_ref[i] * ambient + gap_flux[i]
        b = k + m
        run_increments(factor, T, ambient, nodes, operators, inc[k:b], speed_power[k:b], moving[k:b], conv_kind,
                       conv, (path_ids[k:b], path_table), nuts, seg_grid, n_seg, overlaps, losses[k:b], record_at[k:b],
                       records)
        duration = 0.0
        for j in range(k, b):
            duration += dts[j]
        clock[0] += duration
        k = b
