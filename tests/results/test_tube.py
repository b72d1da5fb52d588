"""The tolerance tube (csv-compare / funnel) against cases whose answer is known by hand."""
from __future__ import annotations

import numpy as np
import pytest
from ballscrew_cosim.results.tube import check_tube, tube_bounds


def _step(t, at):
    return np.where(t >= at, 1.0, 0.0)


def test_shifted_step_inside_when_the_shift_is_within_the_time_tolerance():
    t = np.arange(0.0, 20.01, 0.5)
    ref = _step(t, 10.0)      # linear between 9.5 (0) and 10.0 (1)
    for shift in (0.5, 1.0):  # dt = 1 s: a shift up to 1 s stays in the tube
        check = check_tube(t, ref, t, _step(t, 10.0 + shift), dt=1.0, dy=0.05)
        assert check.passed, shift


def test_shifted_step_outside_exactly_where_the_rectangles_no_longer_reach():
    t = np.arange(0.0, 20.01, 0.5)
    ref = _step(t, 10.0)
    check = check_tube(t, ref, t, _step(t, 13.0), dt=1.0, dy=0.05)
    # by hand: at t the lower bound is min(ref over [t-1, t+1]) - 0.05; the reference is 1 from
    # t = 10 on, so the lower bound is 0.95 for t >= 11, where the candidate is still 0 up to 12.5
    outside = t[check.outside]
    np.testing.assert_array_equal(outside, [11.0, 11.5, 12.0, 12.5])
    assert check.first_outside_s == 11.0
    np.testing.assert_allclose(check.excess[check.outside], 0.95)  # 0.95 - 0


def test_step_as_a_jump_at_one_time():
    """A repeated time is a jump (an event): both values belong to the reference."""
    t_ref = np.array([0.0, 5.0, 5.0, 10.0])
    y_ref = np.array([0.0, 0.0, 1.0, 1.0])
    lo, hi = tube_bounds(t_ref, y_ref, np.array([3.0, 4.0, 6.0, 7.0]), dt=1.0, dy=0.1)
    np.testing.assert_allclose(lo, [-0.1, -0.1, -0.1, 0.9])  # the window [5, 7] at t = 6 holds the 0 at 5
    np.testing.assert_allclose(hi, [0.1, 1.1, 1.1, 1.1])


def test_spike_narrower_than_the_time_tolerance():
    t = np.arange(0.0, 20.01, 0.1)
    base = np.zeros_like(t)
    spike = np.where(np.isclose(t, 10.0), 1.0, 0.0)     # 0.2 s wide at its foot, dt = 1 s
    # the tube of a reference with the spike holds a candidate without it (lower bound stays -dy) ...
    assert check_tube(t, spike, t, base, dt=1.0, dy=0.05).passed
    # ... and the spike moved by less than dt
    moved = np.where(np.isclose(t, 10.7), 1.0, 0.0)
    assert check_tube(t, spike, t, moved, dt=1.0, dy=0.05).passed
    # a spike in the candidate only is outside: dt widens the tube in time, not in value
    check = check_tube(t, base, t, spike, dt=1.0, dy=0.05)
    np.testing.assert_allclose(t[check.outside], [10.0])
    np.testing.assert_allclose(check.excess[check.outside], 0.95)


def test_slow_drift_leaves_the_tube_at_the_known_time():
    # reference y = a t, candidate y = (a + b) t: the upper bound is a (t + dt) + dy (the curve
    # shifted left by dt), crossed where b t = a dt + dy: t* = (0.01 * 10 + 0.05) / 0.001 = 150 s
    a, b, dt, dy = 0.01, 0.001, 10.0, 0.05
    t = np.arange(0.5, 300.0, 1.0)
    check = check_tube(t, a * t, t, (a + b) * t, dt=dt, dy=dy)
    assert check.first_outside_s == pytest.approx(150.5)      # the first sample after 150 s
    assert np.all(check.outside[t > 150.0]) and not np.any(check.outside[t < 150.0])


def test_tube_bounds_equal_the_brute_force_envelope():
    """Oracle: the envelope of the rectangles swept along the piecewise-linear curve, sampled densely."""
    rng = np.random.default_rng(1)
    t_ref = np.cumsum(rng.uniform(0.1, 1.0, 60))
    y_ref = np.cumsum(rng.normal(size=60))
    q = np.linspace(t_ref[0] - 0.5, t_ref[-1] + 0.5, 400)
    lo, hi = tube_bounds(t_ref, y_ref, q, dt=0.7, dy=0.2)
    dense = np.linspace(t_ref[0], t_ref[-1], 200001)
    yd = np.interp(dense, t_ref, y_ref)
    for i in range(0, q.size, 37):
        w = (dense >= q[i] - 0.7) & (dense <= q[i] + 0.7)
        # dense sampling misses at most one step of slope: tolerance = max slope * spacing
        step = np.max(np.abs(np.diff(y_ref) / np.diff(t_ref))) * (dense[1] - dense[0])
        assert hi[i] == pytest.approx(yd[w].max() + 0.2, abs=step)
        assert lo[i] == pytest.approx(yd[w].min() - 0.2, abs=step)


def test_points_beyond_the_reference_time_range_are_outside():
    t = np.arange(0.0, 10.01, 1.0)
    check = check_tube(t, t * 0, np.array([5.0, 10.5, 12.0]), np.zeros(3), dt=1.0, dy=0.1)
    np.testing.assert_array_equal(check.outside, [False, False, True])  # 10.5 is within dt of the end
    assert np.isinf(check.excess[2])
