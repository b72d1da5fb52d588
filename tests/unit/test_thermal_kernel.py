"""The compiled time loop (ballscrew_thermal.kernel) against plain SciPy/LAPACK.

References: the performance contract (the factorised solve reused, the time step within 1.5x
of one solve); LAPACK dpbtrf/dpbtrs (upper band storage). Tolerances: the banded solve agrees with
scipy.linalg.solveh_banded to 1e-12 relative (round-off of a well-conditioned system) and is bit for
bit the substitution of the netlib reference DTBSV (BLAS 3.11, the two calls of LAPACK dpbtrs) on the
full band; a run of the
model agrees with a per-step NumPy + dpbtrs implementation of the same scheme to 1e-10 K at every
node (round-off, accumulated over the run); the time-mean nut overlap agrees with a 4000-point
quadrature of the box overlap to 1e-7 m (the quadrature's error) and sums to the nut length to
1e-12 m.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from ballscrew_rig import default_rig_path, load_rig
from ballscrew_thermal import ThermalInputs, ThermalModel
from ballscrew_thermal import convection as cv
from ballscrew_thermal.heat_sources import fixed_bearing_heat_W, loose_bearing_heat_W
from ballscrew_thermal.kernel import (
    banded_solve,
    envelope_start,
    repeat_banded_solve,
)
from ballscrew_thermal.moving_contact import mean_overlap
from ballscrew_thermal.state import ThermalState
from scipy.linalg import lapack


@pytest.fixture(scope="module")
def rig():
    return load_rig(default_rig_path())


def _random_spd_band(n: int, kd: int, seed: int = 0) -> np.ndarray:
    """Upper band storage (kd + 1, n) of a random SPD banded matrix (diagonally dominant)."""
    rng = np.random.default_rng(seed)
    ab = np.zeros((kd + 1, n))
    for d in range(1, kd + 1):
        ab[kd - d, d:] = rng.uniform(-1.0, 1.0, n - d)
    ab[kd] = 2.0 * kd + rng.uniform(0.5, 1.5, n)
    return ab


@pytest.mark.parametrize("n, kd", [(50, 1), (300, 7), (698, 19)])
def test_banded_solve_matches_solveh_banded_and_dpbtrs(n, kd):
    ab = _random_spd_band(n, kd, seed=n)
    b = np.random.default_rng(1).uniform(250.0, 350.0, n)
    expected = scipy.linalg.solveh_banded(ab, b, lower=False)
    factor, info = lapack.dpbtrf(np.asfortranarray(ab), lower=0)
    assert info == 0
    x = b.copy()
    banded_solve(np.asfortranarray(factor), x)
    np.testing.assert_allclose(x, expected, rtol=1e-12, atol=0.0)
    direct, _ = lapack.dpbtrs(factor, b, lower=0)
    np.testing.assert_allclose(x, direct, rtol=1e-12, atol=0.0)
    out = np.empty_like(b)
    repeat_banded_solve(np.asfortranarray(factor), b, out, 3)
    np.testing.assert_array_equal(out, x)


def _netlib_dpbtrs(ab: np.ndarray, b: np.ndarray) -> np.ndarray:
    """LAPACK dpbtrs (uplo 'U') as the netlib reference does it: DTBSV('U', 'T', 'N') then
    DTBSV('U', 'N', 'N'), transcribed loop for loop from the reference BLAS (0-based), over the whole
    band, zeros included, in Python floats (IEEE double, no fused multiply-add)."""
    kd, n = ab.shape[0] - 1, ab.shape[1]
    x = [float(v) for v in b]
    for j in range(n):                                   # U^T y = b
        temp = x[j]
        for i in range(max(0, j - kd), j):
            temp = temp - float(ab[kd + i - j, j]) * x[i]
        x[j] = temp / float(ab[kd, j])
    for j in range(n - 1, -1, -1):                       # U x = y
        if x[j] != 0.0:
            x[j] = x[j] / float(ab[kd, j])
            temp = x[j]
            for i in range(j - 1, max(0, j - kd) - 1, -1):
                x[i] = x[i] - temp * float(ab[kd + i - j, j])
    return np.array(x)


def _profile_spd_band(n: int, kd: int, seed: int) -> np.ndarray:
    """Upper band storage of a random SPD matrix whose columns start at random rows within the band
    (a variable envelope, as after reverse Cuthill-McKee)."""
    ab = _random_spd_band(n, kd, seed)
    first = np.random.default_rng(seed + 1).integers(0, kd + 1, n)    # leading zeros per column
    for j in range(n):
        ab[:min(first[j], kd), j] = 0.0
    return ab


def test_envelope_solve_is_the_reference_dtbsv_bit_for_bit(rig):
    """The time loop's substitution skips the zeros above each column's first non-zero: the same
    operations in the same order as the netlib reference (products with exact zeros add nothing),
    hence the same bits, on the model's factor and on random profiles. Against OpenBLAS' dpbtrs it
    agrees to round-off only (its ddot sums in blocks with fused multiply-adds): 1e-12 above."""
    system = ThermalModel(rig, rig.thermal_parameters.calibrated, time_increment_s=6.0).system
    factors = [system.factor(6.0).factor]
    for n, kd in [(200, 9), (400, 30)]:
        f, info = lapack.dpbtrf(np.asfortranarray(_profile_spd_band(n, kd, seed=n)), lower=0)
        assert info == 0
        factors.append(np.asfortranarray(f))
    rng = np.random.default_rng(5)
    for ab in factors:
        kd, n = ab.shape[0] - 1, ab.shape[1]
        start = envelope_start(ab)
        for j in range(n):                # above the start only zeros, at the start a non-zero
            assert not ab[max(0, kd - j):kd - (j - start[j]), j].any()
            assert start[j] == j or ab[kd - (j - start[j]), j] != 0.0
        assert (start > np.arange(n) - kd).mean() > 0.5       # most columns skip zeros: the test means something
        b = rng.uniform(250.0, 350.0, n) * rng.uniform(1.0, 1e4, n)
        x = b.copy()
        banded_solve(ab, x)
        np.testing.assert_array_equal(x, _netlib_dpbtrs(ab, b))


def _box_overlap(centre: np.ndarray, half: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Overlap [m] of the nuts [c - half, c + half] (any shape) with the segments [lo, hi]."""
    return np.maximum(np.minimum(centre[..., None] + half, hi) - np.maximum(centre[..., None] - half, lo), 0.0)


@pytest.mark.slow
def test_mean_overlap_is_the_time_mean_of_the_box_overlap(rig):
    m = ThermalModel(rig, rig.thermal_parameters.calibrated).system
    lo, hi = m.nuts.segment_lo_m, m.nuts.segment_hi_m
    start, stop = rig.nut_center_range_m()
    rng = np.random.default_rng(4)
    p0 = rng.uniform(start + 0.01, stop - 0.01, 6)
    paths = np.stack([p0, p0 + rng.uniform(-0.01, 0.01, 6), p0 + rng.uniform(-0.01, 0.01, 6)], axis=1)
    paths[0, 1:] = paths[0, 0]                       # at rest in both sub-intervals
    paths[1, 2] = paths[1, 1]                        # moving, then at rest
    paths = np.clip(paths, start, stop)
    got = m.mean_overlap(paths)
    fine = np.linspace(0.0, 1.0, 4001)[:-1] + 0.5 / 4000           # midpoints of 4000 sub-steps
    for b, path in enumerate(paths):
        for j, (offset, length) in enumerate(zip(m.nuts.offset_m, m.nuts.length_m)):
            # piecewise-linear path through the samples, two equal sub-intervals
            t = np.concatenate([path[0] + (path[1] - path[0]) * fine, path[1] + (path[2] - path[1]) * fine])
            expected = _box_overlap(t + offset, 0.5 * length, lo, hi).mean(axis=0)
            np.testing.assert_allclose(got[b, j], expected, rtol=0.0, atol=1e-7)
            assert got[b, j].sum() == pytest.approx(length, abs=1e-12)
    at_rest = mean_overlap(paths[:, :1].copy(), m.nuts.offset_m, 0.5 * m.nuts.length_m, float(lo[0]),
                           float(hi[0] - lo[0]), lo.size)
    for j, (offset, length) in enumerate(zip(m.nuts.offset_m, m.nuts.length_m)):
        np.testing.assert_allclose(at_rest[:, j], _box_overlap(paths[:, 0] + offset, 0.5 * length, lo, hi),
                                   rtol=0.0, atol=1e-15)


def _reference_increment(system, state: ThermalState, T: np.ndarray, inputs: ThermalInputs, dt: float) -> np.ndarray:
    """One implicit Euler increment of the model's scheme in plain NumPy/SciPy, solved by a direct
    LAPACK dpbtrs call (the nut at rest over the increment, one speed sample); the lagged convection
    and gap terms from ``state``."""
    s, p, rig = system, system.params, system.rig
    c, nuts = s.convection, s.nuts
    w = abs(inputs.spindle_speed_rad_s)
    amb = inputs.ambient_temperature_K
    q_fix = fixed_bearing_heat_W(rig, p, w)
    q_loose = loose_bearing_heat_W(rig, p, w)
    q_ns = inputs.nut_friction_torque_Nm * w * p.nut_screw_factor
    # convection: forced part at this speed, free part from the state's last refresh
    speed = c.kind_scale[c.kind] * w
    forced = state.h_coef * speed ** c.kind_exponent[c.kind]
    h = np.where(speed > 0, np.maximum(np.maximum(forced, state.h_move_free), state.h_still), state.h_still)
    d = c.weights.T @ ((h - c.h_ref) * c.area_m2)
    source = dt * (q_fix * s.fixed_source + q_loose * s.loose_source + 0.5 * q_ns * nuts.source
                   + (c.nodal_ref + s.ground) * amb + state.gap_flux + d * amb)
    # moving nut-screw contact, explicit: overlap of every nut with every segment, nut at rest
    overlap = np.stack([_box_overlap(np.array(inputs.nut_position_m + off), 0.5 * length, nuts.segment_lo_m,
                                     nuts.segment_hi_m) for off, length in zip(nuts.offset_m, nuts.length_m)])
    g = overlap * nuts.conductance_per_m[:, None] * dt
    pm = s.pins @ T
    ns, nn = nuts.n_segments, nuts.n_nuts
    t_seg, t_nut = pm[:ns], pm[ns:ns + nn]
    flux = np.zeros(pm.size)
    flux[:ns] = (g * (t_nut[:, None] - t_seg[None, :])).sum(axis=0) \
        + overlap.T @ (0.5 * dt * q_ns * nuts.heat_share / nuts.length_m)
    flux[ns:ns + nn] = (g * (t_seg[None, :] - t_nut[:, None])).sum(axis=1)
    rhs = (s.capacity - dt * d) * T + source + s.pins_T @ flux
    x, info = lapack.dpbtrs(s.factor(dt).factor, rhs, lower=0)
    assert info == 0
    return x


def _python_refresh(system, state: ThermalState) -> None:
    """The convection refresh with SciPy products and the correlations called from Python one
    surface at a time (what kernel.refresh_convection does in one compiled call), from the state's
    temperatures and inputs, in place."""
    net, amb = system.network, state.inputs.ambient_temperature_K
    T = state.temperatures_K
    t_surf = system.convection.weights @ T
    for k, s in enumerate(net.convection):
        ts = float(t_surf[k])
        state.h_still[k] = cv.heat_transfer_coefficient(s.still_case, s.still_length_m, 0.0, ts, amb)
        if s.moving_case in cv.FORCED_EXPONENT:
            state.h_coef[k] = cv.heat_transfer_coefficient(s.moving_case, s.moving_length_m, 1.0, ts, amb)
            state.h_move_free[k] = 0.0
        else:
            state.h_coef[k] = 0.0
            state.h_move_free[k] = cv.heat_transfer_coefficient(s.moving_case, s.moving_length_m, 0.0, ts, amb)
    pm = system.pins @ T
    base = system.nuts.n_segments + system.nuts.n_nuts
    for k, gp in enumerate(net.gaps):
        ta, tb = pm[base + 2 * k], pm[base + 2 * k + 1]
        state.gap_lag[k] = cv.h_horizontal_gap(gp.width_m, max(ta, tb), min(ta, tb)) * gp.area_m2 \
            - system.gap_reference_W_K[k]
    flux = np.zeros(system.pins.shape[0])
    fg = state.gap_lag * (pm[base::2] - pm[base + 1::2])
    flux[base::2] = -fg
    flux[base + 1::2] = fg
    state.gap_flux = system.pins_T @ flux
    state.refreshed_at_s = state.time_s


@pytest.mark.slow
@pytest.mark.parametrize("spread_K", [0.0, 3.0, 40.0])
def test_compiled_convection_refresh_matches_per_surface_evaluation(rig, spread_K):
    """Surfaces hotter and colder than the air (both buoyancy branches of the horizontal plates),
    gaps below and above the critical Rayleigh number: the compiled refresh (PIN means, gap fluxes in
    the loop) agrees with SciPy products and per-surface calls of the correlations to round-off
    (1e-12 relative: the PIN means are summed in a different order). The correlations themselves
    are tied to ht in test_thermal_convection.py."""
    model = ThermalModel(rig, rig.thermal_parameters.calibrated)
    rng = np.random.default_rng(3)
    T = 293.15 + spread_K * rng.uniform(-0.5, 1.0, model.system.n_nodes)
    states = []
    for _ in range(2):
        st = ThermalState.initial(model.system)
        st.temperatures_K = T.copy()
        st.inputs = ThermalInputs(0.0, rig.nut_center_range_m()[0], 0.0, 295.0)
        states.append(st)
    compiled, ref = states
    model.stepper.refresh_convection(compiled)
    _python_refresh(model.system, ref)
    for name in ("h_still", "h_move_free", "h_coef", "gap_lag", "gap_flux"):
        a, b = getattr(compiled, name), getattr(ref, name)
        scale = max(np.abs(b).max(), 1e-30)
        assert np.abs(a - b).max() <= 1e-12 * scale, (name, np.abs(a - b).max(), scale)
    assert np.any(ref.h_coef > 0) and np.any(ref.h_move_free > 0)


def test_run_matches_a_per_step_scipy_reference(rig):
    interval = 20.0        # several convection refreshes within the run
    model = ThermalModel(rig, rig.thermal_parameters.calibrated, convection_update_interval_s=interval)
    system = model.system
    ref = ThermalState.initial(system)
    lo, hi = rig.nut_center_range_m()
    rng = np.random.default_rng(7)
    T = ref.temperatures_K.copy()
    for k in range(90):
        inputs = ThermalInputs(float(rng.uniform(-150.0, 150.0)), float(rng.uniform(lo, hi)),
                               float(rng.uniform(0.0, 1.0)), 293.15)
        model.step(1.0, inputs)
        # the reference refreshes free convection and gaps per surface (_python_refresh), at the
        # same times and from its own temperatures
        if k == 0 or ref.time_s - ref.refreshed_at_s >= interval - 1e-9:
            ref.temperatures_K, ref.inputs = T, inputs
            _python_refresh(system, ref)
        T = _reference_increment(system, ref, T, inputs, 1.0)
        ref.time_s += 1.0
    diff = np.abs(model.state.temperatures_K - T).max()
    assert diff < 1e-10, diff
    assert np.ptp(T) > 1.0          # the run heated the rig unevenly: the comparison means something


def test_long_held_steps_refresh_as_the_per_step_reference(rig):
    """A step of many increments runs its convection refreshes inside the compiled loop
    (kernel.run_blocks): every ``interval`` of model time, after an ambient change, and across a
    shorter last increment (a second factor). The per-increment NumPy reference refreshes by the
    rule itself (elapsed >= interval - 1e-9 s, or a new ambient): same temperatures to 1e-10 K
    (round-off accumulated over the run; a refresh one increment early or late moves them by
    about 1e-6 K)."""
    interval = 20.0
    model = ThermalModel(rig, rig.thermal_parameters.calibrated, convection_update_interval_s=interval)
    system = model.system
    ref = ThermalState.initial(system)
    lo, hi = rig.nut_center_range_m()
    T = ref.temperatures_K.copy()
    steps = [(45.0, ThermalInputs(120.0, lo + 0.1, 0.6, 293.15)), (45.5, ThermalInputs(-80.0, hi - 0.1, 0.3, 293.15)),
             (31.0, ThermalInputs(60.0, 0.5 * (lo + hi), 0.8, 296.15))]
    for dt_s, inputs in steps:
        model.step(dt_s, inputs)
        dts = [1.0] * int(dt_s) + ([dt_s - int(dt_s)] if dt_s % 1 else [])
        for dt in dts:
            if ref.inputs is None or ref.inputs.ambient_temperature_K != inputs.ambient_temperature_K \
                    or ref.time_s - ref.refreshed_at_s >= interval - 1e-9:
                ref.temperatures_K, ref.inputs = T, inputs
                _python_refresh(system, ref)
            ref.inputs = inputs
            T = _reference_increment(system, ref, T, inputs, dt)
            ref.time_s += dt
    assert model.state.time_s == ref.time_s == 121.5
    assert model.state.refreshed_at_s == ref.refreshed_at_s
    diff = np.abs(model.state.temperatures_K - T).max()
    assert diff < 1e-10, diff
    assert np.ptp(T) > 1.0


def test_records_stored_by_the_loop_match_chunked_runs(rig):
    """simulate's records (temperatures stored by the compiled loop, rows assembled afterwards) equal
    the outputs after the same increments run as separate simulate calls (one record each): sensors
    to 1e-10 K, energy accounts to 1e-9 relative (summation order), the other columns exactly."""
    import math

    from ballscrew_rig import PendulumCycle

    cycle = PendulumCycle(0.5, 800.0 * 2.0 * math.pi / 60.0, 100.0, 1.0, rig.nut_center_range_m()[0],
                          rig.spindle.thread.lead_m)
    kw = dict(convection_update_interval_s=50.0)
    whole = ThermalModel(rig, rig.thermal_parameters.calibrated, **kw)
    log = whole.simulate(cycle, 370.0, 0.4, 293.15, record_every_s=37.0)
    chunked = ThermalModel(rig, rig.thermal_parameters.calibrated, **kw)
    rows = [chunked.simulate(cycle, 37.0, 0.4, 293.15, 37.0, cycle_time_offset_s=37.0 * i).iloc[-1]
            for i in range(10)]
    assert len(log) == 11 and list(log.columns) == list(rows[0].index)
    assert np.abs(whole.state.temperatures_K - chunked.state.temperatures_K).max() < 1e-10
    for r, row in enumerate(rows, start=1):
        for name, value in row.items():
            got = log.iloc[r][name]
            if name.startswith("T"):
                assert abs(got - value) < 1e-10, (r, name)
            elif name in ("stored_energy_J", "heat_in_J", "heat_out_J"):
                assert abs(got - value) <= 1e-9 * max(abs(value), 1.0), (r, name)
            elif name != "energy_balance_rel":
                assert got == value, (r, name, got, value)
    final = whole.outputs()
    assert all(log.iloc[-1][k] == v for k, v in final.items())


def test_every_compiled_source_is_in_the_cache_key():
    """compile_cache keys the numba cache by the content of COMPILED_SOURCES together (a kernel embeds
    the kernels it calls from other files): every file of the package with numba code is listed."""
    from pathlib import Path

    from ballscrew_thermal import compile_cache

    package = Path(compile_cache.__file__).parent
    compiled = {f.name for f in package.glob("*.py") if "@njit" in f.read_text()}
    assert compiled == set(compile_cache.COMPILED_SOURCES)
