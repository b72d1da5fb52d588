"""Pendulum operating cycle: position is exactly the integral of speed."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from ballscrew_rig import PendulumCycle

RPM = 2 * math.pi / 60


@pytest.fixture(params=["trapezoid", "triangle", "no_dwell"])
def cycle(request):
    if request.param == "trapezoid":
        return PendulumCycle(0.5, 500 * RPM, 3000 * RPM, 0.5, 0.65, 0.01)
    if request.param == "triangle":  # too short to reach the maximum speed
        return PendulumCycle(0.002, 2000 * RPM, 100 * RPM, 0.2, 0.70, 0.01)
    return PendulumCycle(0.3, 1000 * RPM, 500 * RPM, 0.0, 0.66, 0.01)


def test_position_is_integral_of_speed(cycle):
    """z(t) - z(0) = P / 2pi * int_0^t omega dt, to 1e-12 relative."""
    period = cycle.period_s
    # breakpoints where the speed profile has kinks, so quad integrates each smooth piece exactly
    tr, tc, ts, dw = cycle.ramp_time_s, cycle.cruise_time_s, cycle.stroke_time_s, cycle.dwell_s
    local = [0, tr, tr + tc, ts, ts + dw, ts + dw + tr, ts + dw + tr + tc, 2 * ts + dw, period]
    for t_end in (0.37 * period, period, 2.5 * period + 0.123):
        pts = sorted({k * period + b for k in range(4) for b in local if k * period + b < t_end} | {t_end})
        integral = sum(quad(cycle.spindle_speed, a, b, epsabs=0, epsrel=1e-13, limit=200)[0]
                       for a, b in zip(pts, pts[1:]))
        expected = cycle.start_position_m + integral * cycle.lead_m / (2 * math.pi)
        assert cycle.nut_position(t_end) == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_angle_travelled_is_integral_of_abs_speed(cycle):
    t_end = 1.7 * cycle.period_s
    ts = np.linspace(0, t_end, 200001)
    w = np.abs(cycle.spindle_speed(ts))
    trapezoid = np.sum((w[1:] + w[:-1]) / 2 * np.diff(ts))
    # trapezoid rule with 2e5 intervals on a piecewise-linear |omega|: error O(h^2) at the kinks only
    assert cycle.angle_travelled(t_end) == pytest.approx(trapezoid, rel=1e-6)


def test_never_leaves_travel_and_reaches_both_ends(cycle):
    ts = np.linspace(0, 3 * cycle.period_s, 30001)
    z = cycle.nut_position(ts)
    lo, hi = cycle.position_range_m()
    assert z.min() >= lo - 1e-15 and z.max() <= hi + 1e-15
    assert z.max() == pytest.approx(hi, abs=1e-6) and z.min() == pytest.approx(lo, abs=1e-15)


def test_speed_limits_and_reversal(cycle):
    ts = np.linspace(0, 2 * cycle.period_s, 20001)
    w = cycle.spindle_speed(ts)
    assert np.max(np.abs(w)) <= cycle.max_speed_rad_s * (1 + 1e-12)
    assert w.max() > 0 and w.min() < 0  # both directions
    # a stroke of length L is exactly L: nut position after the forward stroke
    assert cycle.nut_position(cycle.stroke_time_s) == pytest.approx(
        cycle.start_position_m + cycle.travel_length_m, rel=1e-14)


@pytest.mark.parametrize("field, value", [("travel_length_m", 0.0), ("max_speed_rad_s", -1.0),
                                          ("dwell_s", float("nan")), ("lead_m", float("inf"))])
def test_bad_parameters_are_refused(field, value):
    args = dict(travel_length_m=0.5, max_speed_rad_s=50.0, acceleration_rad_s2=300.0, dwell_s=0.5,
                start_position_m=0.65, lead_m=0.01)
    args[field] = value
    with pytest.raises(ValueError, match=field):
        PendulumCycle(**args)


@pytest.mark.parametrize("dwell_s", [0.0, 0.5])
@pytest.mark.parametrize("max_speed_rpm", [500.0, 3000.0])      # trapezoidal and triangular strokes
def test_one_time_as_a_float_is_the_array_value_bit_for_bit(dwell_s, max_speed_rpm):
    """spindle_speed and nut_position of a float (the scalar path) equal the array expressions at
    the same times to the bit: 4000 random times over 30 periods, every knot and its neighbours
    one ulp away (the branches switch there), and t = 0."""
    c = PendulumCycle(0.5, max_speed_rpm * math.pi / 30, 3000 * math.pi / 30, dwell_s, 0.1, 0.01)
    rng = np.random.default_rng(7)
    knots = c.speed_knots_s(0.0, 3 * c.period_s)
    times = np.concatenate([[0.0], rng.uniform(0, 30 * c.period_s, 4000), knots,
                            np.nextafter(knots, 0), np.nextafter(knots, np.inf)])
    for f in (c.spindle_speed, c.nut_position):
        vector = f(times)
        scalar = np.array([f(float(t)) for t in times])
        np.testing.assert_array_equal(scalar, vector)
        assert all(isinstance(f(float(t)), float) for t in times[:5])
    with pytest.raises(ValueError, match="finite and >= 0"):
        c.nut_position(-1.0)
    with pytest.raises(ValueError, match="finite and >= 0"):
        c.spindle_speed(float("nan"))
