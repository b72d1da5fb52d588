"""One discretisation of the operating cycle: the heat of every increment is
the time integral of the speed-dependent sources over the cycle's speed, and a run stepped chunk by
chunk is the same run."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ballscrew_rig import PendulumCycle, default_rig_path, load_rig
from ballscrew_rig.friction_curve import FrictionCurve, friction_curve_speeds_rad_s
from ballscrew_rig.vocabulary import SENSOR_NAMES
from ballscrew_thermal import ThermalModel
from ballscrew_thermal.cycle_heat import SpeedPieces, geometric_breakpoints
from ballscrew_thermal.heat_sources import fixed_bearing_heat_W, loose_bearing_heat_W

RPM = 2 * math.pi / 60
FINE_S = 1e-4
"""Grid of the independent reference quadrature [s]."""


@pytest.fixture(scope="module")
def rig():
    return load_rig(default_rig_path())


def reference_cycle(rig, acceleration_rpm_s: float = 3000.0) -> PendulumCycle:
    """scenarios/wzl_500rpm_*.yaml: 500 mm stroke, 500 rpm, 0.5 s dwell, from the first position
    (3000 rpm/s: ramps of 1/6 s, off any increment grid)."""
    return PendulumCycle(0.5, 500 * RPM, acceleration_rpm_s * RPM, 0.5, rig.nut_center_range_m()[0],
                         rig.spindle.thread.lead_m)


def steinert_like(rig) -> FrictionCurve:
    """A Stribeck-shaped torque over speed (high at standstill, a minimum in the mixed regime, an EHD
    rise ~ omega^0.7), as the Steinert model gives it (thesis Fig. 35), at the rig's curve speeds."""
    w = friction_curve_speeds_rad_s(rig)
    return FrictionCurve(w, 0.25 + 0.35 * np.exp(-w / 8.0) + 0.02 * w ** 0.7)


def fine_energy_J(cycle, power, t0: float, t1: float) -> float:
    """Trapezoid integral of power(|omega(t)|) on a 1e-4 s grid (numpy, independent of the
    quadrature under test: no knots, no breakpoints)."""
    t = np.linspace(t0, t1, int(round((t1 - t0) / FINE_S)) + 1)
    f = power(np.abs(cycle.spindle_speed(t)))
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))


@pytest.mark.parametrize("kind", ["trapezoid", "triangle", "no_dwell"])
def test_speed_is_linear_between_the_knots(rig, kind):
    """|omega(t)| is linear between consecutive speed_knots_s (checked at 9 interior points of every
    piece against the chord, 1e-9 relative to the peak speed); the knots are the thesis cycle's
    ramp/cruise/dwell boundaries (the list of tests/unit/test_cycle.py), no more."""
    cycle = {"trapezoid": PendulumCycle(0.5, 500 * RPM, 3000 * RPM, 0.5, 0.65, 0.01),
             "triangle": PendulumCycle(0.002, 2000 * RPM, 100 * RPM, 0.2, 0.70, 0.01),
             "no_dwell": PendulumCycle(0.3, 1000 * RPM, 500 * RPM, 0.0, 0.66, 0.01)}[kind]
    t0, t1 = 0.3 * cycle.period_s, 2.7 * cycle.period_s
    knots = cycle.speed_knots_s(t0, t1)
    tr, tc, ts, dw, period = cycle.ramp_time_s, cycle.cruise_time_s, cycle.stroke_time_s, cycle.dwell_s, cycle.period_s
    local = [0, tr, tr + tc, ts, ts + dw, ts + dw + tr, ts + dw + tr + tc, 2 * ts + dw]
    expected = sorted({round(k * period + b, 9) for k in range(4) for b in local if t0 < k * period + b < t1})
    assert np.allclose(knots, expected, rtol=0, atol=1e-9)
    edges = np.concatenate([[t0], knots, [t1]])
    frac = np.linspace(0.1, 0.9, 9)
    for a, b in zip(edges[:-1], edges[1:]):
        wa, wb = abs(cycle.spindle_speed(a)), abs(cycle.spindle_speed(b))
        w = np.abs(cycle.spindle_speed(a + (b - a) * frac))
        assert np.allclose(w, wa + (wb - wa) * frac, rtol=0, atol=1e-9 * cycle.peak_speed_rad_s)


@pytest.mark.parametrize("increment_s", [1.0, 6.0])
@pytest.mark.parametrize("curve", ["measured", "steinert_like"])
@pytest.mark.parametrize("acceleration_rpm_s", [3000.0, 356.0])
def test_increment_heat_is_the_integral_of_torque_times_speed(rig, increment_s, curve, acceleration_rpm_s):
    """A pendulum cycle with dwell heats the nut by the integral of M(omega(t)) omega(t) dt.
    Every increment's nut heat against a 1e-4 s trapezoid of the cycle's speed (numpy): the
    quadrature is exact for the piecewise-linear speed and torque, the trapezoid's own error is
    O(1e-4^2) at the kinks, so 1e-6 relative per increment (the issue asks 1 %). Also the bearings
    (Eq. 34, 35, 46-48 evaluated on the same fine grid; the loose bearings with the breakpoints
    ThermalModel.simulate uses), 1e-6."""
    cycle = reference_cycle(rig, acceleration_rpm_s)
    torque = FrictionCurve.measured(rig) if curve == "measured" else steinert_like(rig)
    duration = 2.0 * cycle.period_s + 0.5 * increment_s
    edges = np.append(np.arange(0.0, duration, increment_s), duration)
    pieces = SpeedPieces.of_cycle(cycle, edges)
    p = rig.thermal_parameters.calibrated

    def nut(w):
        return torque.torque_Nm_at(w) * w

    # Eq. 47/48 change branch at nu n = 2000 (n in rpm)
    palmgren_branch = 2000.0 / rig.bearings.loose.grease_base_oil_viscosity_mm2_s * RPM
    sources = {"nut": (nut, torque.speeds_rad_s),
               "loose": (lambda w: loose_bearing_heat_W(rig, p, w),
                         geometric_breakpoints(palmgren_branch, cycle.peak_speed_rad_s)),
               "fixed": (lambda w: fixed_bearing_heat_W(rig, p, w), [])}
    for name, (power, breaks) in sources.items():
        mean = pieces.mean_power_W(power, breaks)
        for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            ref = fine_energy_J(cycle, power, a, b)
            assert mean[i] * (b - a) == pytest.approx(ref, rel=1e-6, abs=1e-9), (name, i)


@pytest.mark.slow
def test_held_peak_torque_against_the_curve_over_3_h(rig):
    """The heat of the nut over 3 h of the 500 rpm reference cycle (the model's heat_in minus a run
    without nut torque, i.e. what the model was fed) with the measured curve equals the cycle's
    integral of M(omega) omega (fine reference over whole periods x their count + the rest), 1e-6.
    Printed for the closing note: the torque held at the peak speed's value (the old Steinert/Olaru
    path) against the curve, and the former per-increment M(mean|omega|) mean|omega|."""
    cycle = reference_cycle(rig)
    duration = 10800.0
    p = rig.thermal_parameters.calibrated
    results = {}
    for name, torque in (("measured", FrictionCurve.measured(rig)), ("steinert_like", steinert_like(rig))):
        curve_peak = float(torque.torque_Nm_at(cycle.peak_speed_rad_s))
        heats = {}
        for label, source in (("curve", torque), ("held_peak", curve_peak), ("none", 0.0)):
            model = ThermalModel(rig, p, time_increment_s=1.0)
            heats[label] = model.simulate(cycle, duration, source, 293.15, 3600.0)["heat_in_J"].iloc[-1]
        nut_curve = heats["curve"] - heats["none"]
        nut_held = heats["held_peak"] - heats["none"]
        # independent: fine trapezoid over one period, times the periods, plus the rest
        periods = math.floor(duration / cycle.period_s)

        def power(w):
            return torque.torque_Nm_at(w) * w * p.nut_screw_factor

        ref = periods * fine_energy_J(cycle, power, 0.0, cycle.period_s) + \
            fine_energy_J(cycle, power, periods * cycle.period_s, duration)
        assert nut_curve == pytest.approx(ref, rel=1e-6)
        # held torque: M(peak) * angle travelled (closed form of the cycle)
        assert nut_held == pytest.approx(curve_peak * p.nut_screw_factor * cycle.angle_travelled(duration), rel=1e-9)
        # the former discretisation: M(mean|omega|) mean|omega| per 1 s increment
        grid = np.arange(0.0, duration + 0.5, 1.0)
        mean_w = np.diff(cycle.angle_travelled(grid))
        former = float(np.sum(torque.torque_Nm_at(mean_w) * mean_w)) * p.nut_screw_factor
        results[name] = (nut_curve, nut_held / nut_curve - 1.0, former / nut_curve - 1.0)
    for name, (heat, held, former) in results.items():
        print(f"3 h 500 rpm, {name}: nut heat {heat / 1e3:.2f} kJ; held peak torque {100 * held:+.2f} %; "
              f"M(mean|w|) mean|w| per 1 s increment {100 * former:+.3f} %")
    assert results["measured"][1] > 0      # the measured curve rises with speed: peak torque overstates


def _sensors(frame_row) -> np.ndarray:
    return np.array([frame_row[s] for s in SENSOR_NAMES])


@pytest.mark.slow
@pytest.mark.parametrize("increment_s", [1.0, 6.0])
def test_chunked_simulate_equals_one_simulate(rig, increment_s):
    """simulate over [t, t + h] with cycle_time_offset_s = t, repeatedly (chunks of 1, 2, 5 and 7
    increments, on the increment grid, across convection refreshes), equals one simulate over the
    whole duration: every sensor at every chunk end to 1e-9 K, every node at the end to 1e-9 K, heat
    in to 1e-9 relative."""
    cycle = reference_cycle(rig, 356.0)
    curve = FrictionCurve.measured(rig)
    chunks = [1, 2, 5, 7] * 6
    duration = increment_s * sum(chunks)
    kw = dict(time_increment_s=increment_s, convection_update_interval_s=30.0)
    whole = ThermalModel(rig, rig.thermal_parameters.calibrated, **kw)
    log = whole.simulate(cycle, duration, curve, 293.15, record_every_s=increment_s)
    chunked = ThermalModel(rig, rig.thermal_parameters.calibrated, **kw)
    t = 0.0
    for n in chunks:
        h = n * increment_s
        row = chunked.simulate(cycle, h, curve, 293.15, record_every_s=h, cycle_time_offset_s=t).iloc[-1]
        t += h
        k = int(round(t / increment_s))
        assert log["time_s"].iloc[k] == pytest.approx(t, abs=1e-9)
        assert np.abs(_sensors(row) - _sensors(log.iloc[k])).max() < 1e-9, t
    assert np.abs(whole.state.temperatures_K - chunked.state.temperatures_K).max() < 1e-9
    assert chunked.outputs()["heat_in_J"] == pytest.approx(whole.outputs()["heat_in_J"], rel=1e-9)
    assert np.ptp(_sensors(log.iloc[-1])) > 0.1      # the run heated the rig: the comparison means something


@pytest.mark.slow
@pytest.mark.parametrize("torque", [-0.1, float("nan"), lambda w: 0.4 - 0.01 * w])
def test_negative_or_non_finite_torque_is_refused_with_its_value(rig, torque):
    """A torque < 0 or NaN where the cycle evaluates it: UserInputError naming the key and the value
    (the function turns negative above 40 rad/s, inside the 500 rpm cycle)."""
    from ballscrew_rig import UserInputError

    model = ThermalModel(rig, rig.thermal_parameters.calibrated)
    with pytest.raises(UserInputError, match=r"'nut_friction_torque_Nm' = (-|nan).*allowed: finite torques >= 0"):
        model.simulate(reference_cycle(rig), 60.0, torque, 293.15, 60.0)
