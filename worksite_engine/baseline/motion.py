"""Rule-based motion primitives: trapezoidal moves and rate-limited steering, evaluated on numpy times."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trapezoid:
    """A move of ``distance`` (signed) from rest to rest: accelerate, cruise, decelerate.

    Starts ``start_s`` after its phase begins. Too short a move for the cruise speed
    becomes triangular (peak speed sqrt(2 d a b / (a + b))).
    """

    distance: float
    speed: float
    accel: float
    decel: float
    start_s: float = 0.0

    @property
    def _profile(self) -> tuple[float, float, float, float]:
        d = abs(self.distance)
        v, a, b = self.speed, self.accel, self.decel
        if d <= 0.0:
            return 0.0, 0.0, 0.0, 0.0
        if d >= v * v / (2 * a) + v * v / (2 * b):
            return v, v / a, (d - v * v / (2 * a) - v * v / (2 * b)) / v, v / b
        peak = math.sqrt(2.0 * d * a * b / (a + b))
        return peak, peak / a, 0.0, peak / b

    @property
    def duration_s(self) -> float:
        _, ta, tc, tb = self._profile
        return ta + tc + tb

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def evaluate(self, tau_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(displacement, speed, acceleration) at phase-local times ``tau_s``."""
        peak, ta, tc, tb = self._profile
        sign = 1.0 if self.distance >= 0 else -1.0
        t = np.asarray(tau_s, dtype=float) - self.start_s
        a, b = self.accel, self.decel
        total = ta + tc + tb
        t1, t2 = np.clip(t, 0.0, ta), np.clip(t - ta, 0.0, tc)
        t3 = np.clip(t - ta - tc, 0.0, tb)
        pos = 0.5 * a * t1**2 + peak * t2 + peak * t3 - 0.5 * b * t3**2
        speed = np.where(
            t < 0, 0.0, np.where(t < ta, a * t, np.where(t < ta + tc, peak, np.where(t < total, b * (total - t), 0.0)))
        )
        acc = np.where(t < 0, 0.0, np.where(t < ta, a, np.where(t < ta + tc, 0.0, np.where(t < total, -b, 0.0))))
        if peak == 0.0:
            zero = np.zeros_like(t)
            return zero, zero, zero
        return sign * pos, sign * speed, sign * acc


def steer_profile(
    peak_rad: float, rate_rad_s: float, duration_s: float, tau_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rate-limited steering over a drive: min(|peak|, r t, r (T - t)), signed; (angle, rate)."""
    t = np.asarray(tau_s, dtype=float)
    up, down = rate_rad_s * t, rate_rad_s * (duration_s - t)
    mag = np.clip(np.minimum(np.minimum(abs(peak_rad), up), down), 0.0, None)
    rate = np.where(
        (t <= 0) | (t >= duration_s) | (mag >= abs(peak_rad)), 0.0, np.where(up < down, rate_rad_s, -rate_rad_s)
    )
    sign = 1.0 if peak_rad >= 0 else -1.0
    return sign * mag, sign * rate


def integrate_pose(
    time_s: np.ndarray,
    speed_m_s: np.ndarray,
    articulation_rad: np.ndarray,
    wheelbase_m: float,
    start: tuple[float, float, float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate dx/dt = v cos h, dy/dt = v sin h, dh/dt = 2 v tan(gamma/2) / L (trapezoidal rule).

    The heading rate is a known function of time, so heading is integrated first and then
    the position; on a fine grid this is the exact ODE solution to second order in the step.
    """
    from scipy.integrate import cumulative_trapezoid

    yaw_rate = 2.0 * speed_m_s * np.tan(articulation_rad / 2.0) / wheelbase_m
    heading = start[2] + cumulative_trapezoid(yaw_rate, time_s, initial=0.0)
    x = start[0] + cumulative_trapezoid(speed_m_s * np.cos(heading), time_s, initial=0.0)
    y = start[1] + cumulative_trapezoid(speed_m_s * np.sin(heading), time_s, initial=0.0)
    return x, y, heading


@dataclass(frozen=True)
class SampledMove:
    """A move given point by point: ``displacement`` (from the phase's start value) at phase-local ``time_s``.

    Evaluated like a :class:`Trapezoid` (displacement, speed, acceleration), linearly between the
    points and held at the ends; speed and acceleration are the gradients of the samples.
    """

    time_s: np.ndarray
    displacement: np.ndarray

    @property
    def end_s(self) -> float:
        return float(self.time_s[-1])

    def evaluate(self, tau_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(tau_s, dtype=float)
        speed = np.gradient(self.displacement, self.time_s)
        accel = np.gradient(speed, self.time_s)
        inside = (t >= self.time_s[0]) & (t <= self.time_s[-1])
        return (
            np.interp(t, self.time_s, self.displacement),
            np.where(inside, np.interp(t, self.time_s, speed), 0.0),
            np.where(inside, np.interp(t, self.time_s, accel), 0.0),
        )
