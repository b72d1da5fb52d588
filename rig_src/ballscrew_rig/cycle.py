"""The pendulum travel of the nuts as the test rig's PLC runs it (thesis §3.1).

Each stroke accelerates at a constant rate to the maximum speed, cruises, and brakes at the same
rate to stand still after exactly the travel length (a triangular profile when the stroke is too
short to reach the maximum speed). The nuts dwell at each reversal. Speed, angle and position are
closed-form, so ``nut_position(t)`` is exactly the integral of ``spindle_speed(t) * lead / 2 pi``.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PendulumCycle:
    """Pendulum travel between ``start_position_m`` and ``start_position_m + travel_length_m``.

    Parameters
    ----------
    travel_length_m
        Stroke length of the nut [m] (> 0).
    max_speed_rad_s
        Maximum spindle speed omega_max [rad/s] (> 0).
    acceleration_rad_s2
        Spindle angular acceleration and deceleration [rad/s^2] (> 0).
    dwell_s
        Stand-still at each reversal [s] (>= 0).
    start_position_m
        Test-nut centre at t = 0 [m]; the first stroke moves towards larger z.
    lead_m
        Screw lead P [m]: the nut moves P per spindle revolution.
    """

    travel_length_m: float
    max_speed_rad_s: float
    acceleration_rad_s2: float
    dwell_s: float
    start_position_m: float
    lead_m: float

    def __post_init__(self) -> None:
        for name in ("travel_length_m", "max_speed_rad_s", "acceleration_rad_s2", "lead_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}; allowed: a finite number > 0")
        if not (math.isfinite(self.dwell_s) and self.dwell_s >= 0):
            raise ValueError(f"dwell_s = {self.dwell_s!r}; allowed: a finite number >= 0")

    # -- stroke geometry (computed once: every sample of the cycle reads them) -----------------------
    @functools.cached_property
    def stroke_angle_rad(self) -> float:
        """Spindle rotation of one stroke, Theta = 2 pi L / P [rad]."""
        return 2.0 * math.pi * self.travel_length_m / self.lead_m

    @functools.cached_property
    def peak_speed_rad_s(self) -> float:
        """Highest speed reached in a stroke (omega_max, or less for a triangular profile) [rad/s]."""
        return min(self.max_speed_rad_s, math.sqrt(self.stroke_angle_rad * self.acceleration_rad_s2))

    @functools.cached_property
    def ramp_time_s(self) -> float:
        return self.peak_speed_rad_s / self.acceleration_rad_s2

    @functools.cached_property
    def cruise_time_s(self) -> float:
        w = self.peak_speed_rad_s
        return (self.stroke_angle_rad - w * w / self.acceleration_rad_s2) / w

    @functools.cached_property
    def stroke_time_s(self) -> float:
        return 2.0 * self.ramp_time_s + self.cruise_time_s

    @functools.cached_property
    def period_s(self) -> float:
        """One forward stroke, dwell, return stroke, dwell [s]."""
        return 2.0 * (self.stroke_time_s + self.dwell_s)

    # -- one stroke (local time tau in [0, stroke_time]) ----------------------------------------
    def _stroke_speed(self, tau: np.ndarray) -> np.ndarray:
        a, w, tr, tc = self.acceleration_rad_s2, self.peak_speed_rad_s, self.ramp_time_s, self.cruise_time_s
        ts = 2 * tr + tc
        return np.where(tau < tr, a * tau, np.where(tau < tr + tc, w, np.maximum(a * (ts - tau), 0.0)))

    def _stroke_angle(self, tau: np.ndarray) -> np.ndarray:
        a, w, tr, tc = self.acceleration_rad_s2, self.peak_speed_rad_s, self.ramp_time_s, self.cruise_time_s
        ts = 2 * tr + tc
        theta = self.stroke_angle_rad
        rest = np.maximum(ts - tau, 0.0)
        return np.where(tau < tr, 0.5 * a * tau * tau,
                        np.where(tau < tr + tc, 0.5 * a * tr * tr + w * (tau - tr), theta - 0.5 * a * rest * rest))

    # -- the cycle --------------------------------------------------------------------------------
    def _phase(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        if np.any(t < 0) or not np.all(np.isfinite(t)):
            raise ValueError("time must be finite and >= 0")
        period = self.period_s
        k = np.floor(t / period)
        u = t - k * period
        return k, u, t

    # -- one time as a float: the same operations as the array expressions above, on Python floats
    # (a coupled run asks for one time at every exchange: the NumPy calls were 0.1 ms per value)
    def _scalar_phase(self, t: float) -> tuple[float, float]:
        if not (math.isfinite(t) and t >= 0):
            raise ValueError("time must be finite and >= 0")
        k = math.floor(t / self.period_s)
        return float(k), t - k * self.period_s

    def _scalar_stroke_speed(self, tau: float) -> float:
        a, w, tr, tc = self.acceleration_rad_s2, self.peak_speed_rad_s, self.ramp_time_s, self.cruise_time_s
        ts = 2 * tr + tc
        return a * tau if tau < tr else (w if tau < tr + tc else max(a * (ts - tau), 0.0))

    def _scalar_stroke_angle(self, tau: float) -> float:
        a, w, tr, tc = self.acceleration_rad_s2, self.peak_speed_rad_s, self.ramp_time_s, self.cruise_time_s
        ts = 2 * tr + tc
        if tau < tr:
            return 0.5 * a * tau * tau
        if tau < tr + tc:
            return 0.5 * a * tr * tr + w * (tau - tr)
        rest = max(ts - tau, 0.0)
        return self.stroke_angle_rad - 0.5 * a * rest * rest

    def _scalar_signed_angle(self, u: float) -> float:
        ts, dw, theta = self.stroke_time_s, self.dwell_s, self.stroke_angle_rad
        if u < ts:
            return self._scalar_stroke_angle(min(max(u, 0.0), ts))
        if u < ts + dw:
            return theta
        if u < 2 * ts + dw:
            return theta - self._scalar_stroke_angle(min(max(u - ts - dw, 0.0), ts))
        return 0.0

    def spindle_speed(self, t: float | np.ndarray) -> float | np.ndarray:
        """Signed spindle speed omega(t) [rad/s]; positive moves the nut towards larger z."""
        if isinstance(t, (float, int)):
            _, u = self._scalar_phase(float(t))
            ts, dw = self.stroke_time_s, self.dwell_s
            if u < ts:
                return self._scalar_stroke_speed(min(max(u, 0.0), ts))
            if u < ts + dw or u >= 2 * ts + dw:
                return 0.0
            return -self._scalar_stroke_speed(min(max(u - ts - dw, 0.0), ts))
        _, u, t_arr = self._phase(t)
        ts, dw = self.stroke_time_s, self.dwell_s
        fwd = self._stroke_speed(np.clip(u, 0, ts))
        back = self._stroke_speed(np.clip(u - ts - dw, 0, ts))
        out = np.where(u < ts, fwd, np.where(u < ts + dw, 0.0, np.where(u < 2 * ts + dw, -back, 0.0)))
        return out if np.ndim(t) else float(out)

    def _signed_angle(self, u: np.ndarray) -> np.ndarray:
        ts, dw, theta = self.stroke_time_s, self.dwell_s, self.stroke_angle_rad
        fwd = self._stroke_angle(np.clip(u, 0, ts))
        back = self._stroke_angle(np.clip(u - ts - dw, 0, ts))
        return np.where(u < ts, fwd, np.where(u < ts + dw, theta, np.where(u < 2 * ts + dw, theta - back, 0.0)))

    def nut_position(self, t: float | np.ndarray) -> float | np.ndarray:
        """Test-nut centre z(t) = z_0 + (P / 2 pi) * integral of omega dt [m]."""
        if isinstance(t, (float, int)):
            _, u = self._scalar_phase(float(t))
            return self.start_position_m + self._scalar_signed_angle(u) * self.lead_m / (2.0 * math.pi)
        _, u, _ = self._phase(t)
        out = self.start_position_m + self._signed_angle(u) * self.lead_m / (2.0 * math.pi)
        return out if np.ndim(t) else float(out)

    def angle_travelled(self, t: float | np.ndarray) -> float | np.ndarray:
        """Integral of |omega| from 0 to t [rad] (for heat that scales with |omega|)."""
        k, u, _ = self._phase(t)
        ts, dw, theta = self.stroke_time_s, self.dwell_s, self.stroke_angle_rad
        fwd = self._stroke_angle(np.clip(u, 0, ts))
        back = self._stroke_angle(np.clip(u - ts - dw, 0, ts))
        within = np.where(u < ts + dw, fwd, theta + back)
        out = k * 2.0 * theta + within
        return out if np.ndim(t) else float(out)

    def speed_knots_s(self, t0_s: float, t1_s: float) -> np.ndarray:
        """The times in the open interval (t0, t1) at which |omega(t)| changes slope [s], sorted.

        The start and end of every acceleration ramp, cruise and dwell (the end of a period, after
        the second dwell, is the start of the next). Between two consecutive knots |omega(t)| is linear in t (constant in a
        cruise or a dwell), so a quadrature over the pieces between the knots sees a smooth speed.
        """
        tr, tc, ts, dw = self.ramp_time_s, self.cruise_time_s, self.stroke_time_s, self.dwell_s
        period = self.period_s
        offsets = np.unique([0.0, tr, tr + tc, ts, ts + dw, ts + dw + tr, ts + dw + tr + tc, 2 * ts + dw])
        k = np.arange(math.floor(t0_s / period), math.floor(t1_s / period) + 1, dtype=float)
        knots = np.unique((k[:, None] * period + offsets[None, :]).ravel())
        return knots[(knots > t0_s) & (knots < t1_s)]

    def mean_abs_speed(self, t0: float, t1: float) -> float:
        """Mean of |omega| over [t0, t1] [rad/s] (exact)."""
        if not t1 > t0:
            raise ValueError(f"t1 = {t1} must be > t0 = {t0}")
        return float((self.angle_travelled(t1) - self.angle_travelled(t0)) / (t1 - t0))

    def position_range_m(self) -> tuple[float, float]:
        """Smallest and largest test-nut centre position of the cycle [m]."""
        return self.start_position_m, self.start_position_m + self.travel_length_m


def split_increments(span_s: float, increment_s: float) -> list[float]:
    """Cut a time span into model increments: ``increment_s`` each and one shorter last one where
    the span is not a multiple of it (a remainder below 1e-9 of the increment joins the previous
    increment, so round-off never makes a vanishing increment) [s]."""
    n = int(math.floor(span_s / increment_s + 1e-9))
    steps = [increment_s] * n
    rest = span_s - n * increment_s
    if rest > 1e-9 * increment_s:
        steps.append(rest)
    elif steps:
        steps[-1] += rest
    return steps
