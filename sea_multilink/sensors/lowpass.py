"""The accelerometer's own low-pass filter: a Butterworth of order 1 or 2 at its ``bandwidth``,
discretised once, for the simulator's sensors, calibration and the loop analysis alike.

The analogue filter, with ω_c = 2π f_c [rad/s], written in states whose first entry is the
output and whose settled value for a constant input x is (x, 0):

    order 1:  ẏ = ω_c (x - y)                                     H(s) = ω_c / (s + ω_c)
    order 2:  ẏ = ω_c v,  v̇ = ω_c (x - y - √2 v)     H(s) = ω_c² / (s² + √2 ω_c s + ω_c²)

(the Butterworth polynomials of scipy.signal.butter(order, ω_c, analog=True)). It is
discretised exactly at the tick Ts with the input held at the tick's own value over the
interval that ends at the tick, s_k = A_d s_{k-1} + B_d x_k, y_k = s_k[0], with
A_d = exp(A Ts) and B_d = A⁻¹ (A_d - I) B: for order 1 this is the filter the simulator has
always run, y_k = a y_{k-1} + (1 - a) x_k with a = exp(-2π f_c Ts) (computed in that closed
form, so order 1 is unchanged to the last bit). Tested against scipy.signal's analogue
Butterworth response (tests/test_sensors.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray
from scipy.signal import lfilter, lfilter_zi

from sea_multilink.config import AccelerometerConfig

FloatArray = NDArray[np.float64]

#: The filter orders a sensor may declare (``filter_order`` in the config).
ORDERS = (1, 2)
#: States per channel in the simulator's compiled filter (the largest order).
N_STATES = 2


@dataclass(frozen=True)
class DiscreteLowPass:
    """One channel's filter at the tick: s_k = A s_{k-1} + B x_k, y_k = s_k[0].

    Attributes:
        A: (N_STATES, N_STATES) transition (zero rows and columns beyond the order).
        B: (N_STATES,) input gain.
        order: 1 or 2.
    """

    A: FloatArray
    B: FloatArray
    order: int

    def transfer_function(self) -> tuple[FloatArray, FloatArray]:
        """(b, a) of y/x in z⁻¹ (for scipy.signal.lfilter): b = [1, 0, ...] adj(I - A z⁻¹) B."""
        r = self.order
        A, B = self.A[:r, :r], self.B[:r]
        a = np.asarray(np.poly(A), dtype=np.float64)  # det(zI - A) in z, i.e. det(I - A z⁻¹) in z⁻¹
        # y/x = e₀ᵀ (I - A z⁻¹)⁻¹ B: numerator coefficients by the series of the resolvent
        # times the denominator (exact for a polynomial of degree r - 1 in z⁻¹)
        b = np.zeros(r)
        M = np.eye(r)
        powers = []
        for _ in range(r):
            powers.append(M[0] @ B)
            M = M @ A
        for i in range(r):
            b[i] = sum(a[i - j] * powers[j] for j in range(i + 1))
        return b, a


def discrete_lowpass(bandwidth: float, order: int, Ts: float) -> DiscreteLowPass:
    """The Butterworth low-pass of ``order`` at ``bandwidth`` [Hz] discretised at Ts [s]."""
    if order not in ORDERS:
        raise ValueError(f"filter order {order} is not allowed; allowed: {list(ORDERS)}")
    A = np.zeros((N_STATES, N_STATES))
    B = np.zeros(N_STATES)
    w = 2 * math.pi * bandwidth
    if order == 1:
        a = float(np.exp(-2 * math.pi * bandwidth * Ts))
        A[0, 0], B[0] = a, 1.0 - a
        return DiscreteLowPass(A, B, 1)
    Ac = np.array([[0.0, w], [-w, -math.sqrt(2.0) * w]])
    Bc = np.array([0.0, w])
    aug = np.zeros((3, 3))
    aug[:2, :2], aug[:2, 2] = Ac * Ts, Bc * Ts
    E = scipy.linalg.expm(aug)  # [[A_d, B_d], [0, 1]]: the exact hold-equivalent
    A[:2, :2], B[:2] = E[:2, :2], E[:2, 2]
    return DiscreteLowPass(A, B, 2)


def filter_settled(x: FloatArray, f: DiscreteLowPass) -> FloatArray:
    """The filter run along axis 0 of x, settled on x[0] before the first sample (as the
    simulator's sensor starts: at rest on its first input)."""
    b, a = f.transfer_function()
    flat = x.reshape(x.shape[0], -1)
    zi = lfilter_zi(b, a)[:, None] * flat[:1]
    y, _ = lfilter(b, a, flat, axis=0, zi=zi)
    return np.asarray(y, dtype=np.float64).reshape(x.shape)


def latency_ticks(latency: float, Ts: float) -> int:
    """The latency [s] in whole ticks, as the simulator's channel delays a reading (``np.rint``;
    the ratio rounded to 6 decimals first, so that a half-tick latency does not flip with the
    last bits of Ts)."""
    return int(np.rint(round(latency / Ts, 6)))


def reading_delay(bandwidth: float, order: int, latency: float, Ts: float) -> float:
    """How late a reading is [s] for signals slow against the filter: the latency in whole
    ticks (:func:`latency_ticks`) plus the discrete filter's group delay at DC,
    (Σ k b_k)/(Σ b_k) - (Σ k a_k)/(Σ a_k) ticks for y/x = Σ b_k z⁻ᵏ / Σ a_k z⁻ᵏ (exact at
    DC; first order: α/(1 - α) ticks, α = e^{-2π f_c Ts})."""
    b, a = discrete_lowpass(bandwidth, order, Ts).transfer_function()
    k_b, k_a = np.arange(len(b)), np.arange(len(a))
    group = float(k_b @ b / b.sum() - k_a @ a / a.sum())
    return (latency_ticks(latency, Ts) + group) * Ts


def reading_delays(accelerometers: Sequence[AccelerometerConfig], Ts: float) -> FloatArray:
    """:func:`reading_delay` [s] of each accelerometer of a config, (k,)."""
    return np.array(
        [reading_delay(a.bandwidth, a.filter_order, a.latency, Ts) for a in accelerometers],
        dtype=np.float64,
    ).reshape(len(accelerometers))
