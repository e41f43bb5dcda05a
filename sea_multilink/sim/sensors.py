"""Sensor models: sampled channels (accelerometers, torque sensors).

Encoders are quantised by the simulator's per-tick kernel (kernels.record_tick) with a
mid-tread quantiser, round(x / step) · step, error uniform in ±step/2: real incremental
encoders truncate, which is an offset of half a count that zeroing at start-up removes, so
the zero-mean quantiser is used.

A :class:`SampledChannel` turns a true signal, evaluated once per control tick, into what a
real sensor delivers: a Butterworth low-pass of order 1 or 2 at its bandwidth, discretised
exactly at the tick rate (:mod:`sea_multilink.sensors.lowpass`; order 1 is
y_k = a y_{k-1} + (1 - a) x_k with a = exp(-2π f_c Ts)), its own output rate (ticks
without a new sample give NaN), white noise, quantisation to its resolution, saturation at
±range, and its latency (rounded to whole ticks). The pipeline order is the electronics':
filter → sample → noise → quantise → saturate → delay.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sea_multilink.sensors.lowpass import N_STATES, discrete_lowpass
from sea_multilink.sim import kernels

FloatArray = NDArray[np.float64]

_NOISE_BLOCK = 4096  # ticks of noise drawn at once (keeps the per-tick path allocation-free)


class SampledChannel:
    """m channels of one kind of sensor, sampled at ``rate`` with latency and noise.

    Args:
        m: number of scalar channels (3 per accelerometer).
        Ts: control period [s]; the channel is updated once per tick.
        rate: output rate [Hz], one per channel; at most one sample per tick is delivered.
        noise: white-noise std per channel [unit].
        resolution: quantisation step per channel [unit] (0: none).
        range_: saturation at ±range per channel [unit].
        latency: output delay per channel [s], rounded to whole ticks.
        bandwidth: low-pass cutoff per channel [Hz], or None for no filter.
        filter_order: Butterworth order of that low-pass per channel (1 or 2).
        rng: numpy Generator for the noise.
    """

    def __init__(
        self,
        m: int,
        Ts: float,
        rate: FloatArray,
        noise: FloatArray,
        resolution: FloatArray,
        range_: FloatArray,
        latency: FloatArray,
        bandwidth: FloatArray | None,
        rng: np.random.Generator,
        filter_order: NDArray[np.int64] | int = 1,
    ):
        self.m, self.Ts, self.rng = m, Ts, rng
        self.period = 1.0 / np.broadcast_to(np.asarray(rate, float), (m,))
        self.noise = np.broadcast_to(np.asarray(noise, float), (m,)).copy()
        self.resolution = np.broadcast_to(np.asarray(resolution, float), (m,)).copy()
        self.range = np.broadcast_to(np.asarray(range_, float), (m,)).copy()
        self.delay_ticks = np.rint(np.broadcast_to(np.asarray(latency, float), (m,)) / Ts).astype(
            np.int64
        )
        self.filtered = bandwidth is not None
        self._A = np.zeros((m, N_STATES, N_STATES))
        self._B = np.zeros((m, N_STATES))
        if bandwidth is not None:
            fc = np.broadcast_to(np.asarray(bandwidth, float), (m,))
            order = np.broadcast_to(np.asarray(filter_order, np.int64), (m,))
            for c in range(m):
                f = discrete_lowpass(float(fc[c]), int(order[c]), Ts)
                self._A[c], self._B[c] = f.A, f.B
        # A channel without quantisation rounds to 1e-12 [unit]: far below any sensor's noise,
        # and it keeps the per-tick path free of masks.
        self._step = np.where(self.resolution > 0, self.resolution, 1e-12)
        depth = int(self.delay_ticks.max(initial=0)) + 1  # m may be 0 (no such sensor)
        self._line = np.full((depth, m), np.nan)  # ring buffer of per-tick outputs
        self._cols = np.arange(m)
        self.reset()

    def reset(self) -> None:
        """Forget the filter state, the sample clock and the delay line."""
        self._lp = np.zeros((self.m, N_STATES))
        self._lp_ready = False
        self._next_sample = np.zeros(self.m)
        self._k = 0
        self._line[:] = np.nan
        self._noise_block = np.empty((0, self.m))
        self._noise_i = 0
        self._sample = np.empty(self.m)

    def _draw_noise(self) -> FloatArray:
        if self._noise_i >= len(self._noise_block):
            self._noise_block = self.rng.standard_normal((_NOISE_BLOCK, self.m)) * self.noise
            self._noise_i = 0
        row = self._noise_block[self._noise_i]
        self._noise_i += 1
        return row

    def step(self, t: float, x_true: FloatArray, out: FloatArray) -> None:
        """Feed the true value at tick time ``t`` [s]; write this tick's output (NaN = none)."""
        ready = self._lp_ready and self.filtered
        kernels.channel_step(
            t, x_true, self._draw_noise(), self._lp, ready, self._A, self._B, self._step,
            self.range,
            self._next_sample, self.period, 1e-9 * self.Ts, self._line, self.delay_ticks,
            self._k, self._sample, out,
        )  # fmt: skip
        self._lp_ready = True
        self._k += 1
