"""Joint-space reference trajectories: minimum-jerk via points and finite Fourier series."""

from __future__ import annotations

import bisect
import math

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import InputError

FloatArray = NDArray[np.float64]


class MinJerkPath:
    """Piecewise minimum-jerk interpolation through via points, at rest at every via point.

    q(t) = q_i + (q_{i+1} - q_i) s(τ), s(τ) = 10τ³ - 15τ⁴ + 6τ⁵, τ = (t - t_i)/(t_{i+1} - t_i);
    constant before the first and after the last via point.

    Args:
        times: strictly increasing via-point times [s], (m,).
        points: via points [rad], (m, n).
    """

    def __init__(self, times: FloatArray, points: FloatArray):
        self.times = [float(x) for x in np.asarray(times, float)]
        self.points = np.atleast_2d(np.asarray(points, float))
        if len(self.times) != len(self.points) or len(self.times) < 1:
            raise InputError(
                f"{len(self.times)} times for {len(self.points)} via points: they must match"
            )
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise InputError(f"via-point times must increase strictly, got {self.times}")
        self._out = np.empty(self.points.shape[1])

    @property
    def duration(self) -> float:
        """Time of the last via point [s]."""
        return self.times[-1]

    def states(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """q_d [rad], q̇_d [rad/s], q̈_d [rad/s²] at the times t [s] (m,), each (m, n), from
        the polynomial itself: q̇ = Δq s'(τ)/T, q̈ = Δq s''(τ)/T² (T the segment's duration;
        |s'| peaks at 15/8, |s''| at 10/√3)."""
        t = np.asarray(t, float)
        times = np.asarray(self.times)
        i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, max(len(times) - 2, 0))
        if len(times) < 2:
            q = np.broadcast_to(self.points[0], (len(t), self.points.shape[1])).copy()
            return q, np.zeros_like(q), np.zeros_like(q)
        T = times[i + 1] - times[i]
        tau = np.clip((t - times[i]) / T, 0.0, 1.0)[:, None]
        dq_seg = self.points[i + 1] - self.points[i]
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
        return (
            self.points[i] + dq_seg * s,
            dq_seg * ds / T[:, None],
            dq_seg * dds / (T**2)[:, None],
        )

    def __call__(self, t: float) -> FloatArray:
        """q_d(t) [rad], (n,). The returned array is reused by the next call."""
        i = bisect.bisect_right(self.times, t) - 1
        if i < 0:
            self._out[:] = self.points[0]
        elif i >= len(self.times) - 1:
            self._out[:] = self.points[-1]
        else:
            tau = (t - self.times[i]) / (self.times[i + 1] - self.times[i])
            s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
            np.subtract(self.points[i + 1], self.points[i], out=self._out)
            self._out *= s
            self._out += self.points[i]
        return self._out


class FourierTrajectory:
    """Finite Fourier series per joint (Swevers et al.), periodic with base frequency f0:

    q_j(t) = q0_j + Σ_l [a_jl / (ω_l) sin(ω_l t) - b_jl / (ω_l) cos(ω_l t)],  ω_l = 2π f0 l

    multiplied by a smooth start/stop window so that it starts and ends at rest at q0.

    Args:
        q0: centre [rad], (n,).
        a, b: coefficients [rad/s], (n, L).
        f0: base frequency [Hz].
        ramp: duration of the cosine window at start and end [s].
        duration: total time [s].
    """

    def __init__(
        self, q0: FloatArray, a: FloatArray, b: FloatArray, f0: float, ramp: float, duration: float
    ):
        self.q0 = np.asarray(q0, float)
        self.a, self.b = np.atleast_2d(a).astype(float), np.atleast_2d(b).astype(float)
        self.w = 2 * math.pi * f0 * np.arange(1, self.a.shape[1] + 1)
        self.ramp, self.duration = ramp, duration
        self._b_const = (self.b / self.w).sum(axis=1)  # makes the series zero at t = 0

    def _window(self, t: float) -> float:
        if t <= 0.0 or t >= self.duration:
            return 0.0
        edge = min(t, self.duration - t)
        return 1.0 if edge >= self.ramp else 0.5 - 0.5 * math.cos(math.pi * edge / self.ramp)

    def __call__(self, t: float) -> FloatArray:
        """q_d(t) [rad], (n,)."""
        wt = self.w * t
        series = (self.a / self.w) @ np.sin(wt) - (self.b / self.w) @ np.cos(wt) + self._b_const
        return self.q0 + self._window(t) * series
