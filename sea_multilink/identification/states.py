"""States for identification from the encoders: offline zero-phase filtering and
differentiation (the paper's offline processing, section 2 and 6.1).

Every signal that enters a regression (q, θ, τ_m) goes through the *same* zero-phase
low-pass, a 4th-order Butterworth at ``cutoff`` [Hz] run forwards and backwards
(``scipy.signal.filtfilt``: no delay, magnitude response |H(f)|², -6 dB at the cutoff);
velocities and accelerations are then central differences (``numpy.gradient``) of the
*filtered* positions. Because the filter is linear and the same on both sides, a regression
y = ψ β that is linear in the signals holds for the filtered signals too, up to the
nonlinear terms (sin q, Coriolis) which vary slowly; what the filter removes (encoder
quantisation, the elastic modes above the cutoff) is removed from both sides alike.

Why not the Savitzky–Golay smoother of :func:`sea_multilink.estimation.differentiation.
offline_smooth`: its q̈ (second derivative of a local cubic) and its q (the fit's value)
have different frequency responses, so in the transition band (the SEA modes, 12-35 Hz on
arm3 and the Panda) the regressor and the torque are filtered differently. Measured on
arm3 (20 s random Fourier excitation, validation on another): validation RMS error of the
yaw joint's torque 2.8 % with the 50 ms Savitzky–Golay window, 0.4 % with this filter at
10 Hz (docs/identification.md).

Default cutoff 10 Hz: above the excitation's harmonics (0.1-0.5 Hz base, 5 harmonics) and
the rig's link mode (4.3 Hz), below the arm modes.

Edges: each contiguous stretch of the log (:func:`sea_multilink.identification.edges.segments`:
a jump in t is a gap) is filtered on its own, and the samples within the filter's settling
time of either end of a stretch are dropped (:mod:`.edges`: 0.48 s at 10 Hz; a recording that
starts or stops in motion rings there by metres per second squared in q̈).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from sea_multilink.errors import IdentificationError
from sea_multilink.identification.edges import segments, settling_time, usable_samples
from sea_multilink.log import SeaLog

FloatArray = NDArray[np.float64]

DEFAULT_CUTOFF_HZ = 10.0
DEFAULT_ORDER = 4


@dataclass(frozen=True)
class IdStates:
    """Filtered signals of a log, (N, n) each, with the edges dropped.

    Attributes:
        t [s]; q, dq, ddq [rad, rad/s, rad/s²]; theta, dtheta, ddtheta (motor, link side);
        tau_m: motor torque [N·m] (re-centred on the ticks, see :func:`id_states`);
        cutoff: the filter's cutoff [Hz].
        n_dropped: ticks left out near the ends of the log and of its gaps (:mod:`.edges`).
    """

    t: FloatArray
    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    theta: FloatArray
    dtheta: FloatArray
    ddtheta: FloatArray
    tau_m: FloatArray
    cutoff: float
    n_dropped: int = 0

    def tau_sp(self, K: FloatArray) -> FloatArray:
        """Spring torque K (θ - q) [N·m] (Eq. 3) of the filtered angles."""
        return np.asarray(K, float) * (self.theta - self.q)


def zero_phase(x: FloatArray, Ts: float, cutoff: float, order: int = DEFAULT_ORDER) -> FloatArray:
    """Butterworth low-pass run forwards and backwards along axis 0 (``filtfilt``)."""
    if not 0 < cutoff < 0.5 / Ts:
        raise IdentificationError(
            f"filter cutoff {cutoff} Hz must be in (0, {0.5 / Ts:g}) Hz (Nyquist at Ts = {Ts} s)"
        )
    b, a = signal.butter(order, cutoff, fs=1.0 / Ts)
    return np.asarray(signal.filtfilt(b, a, np.asarray(x, float), axis=0), dtype=np.float64)


def zero_phase_states(
    x: FloatArray, t: FloatArray, Ts: float, cutoff: float, order: int = DEFAULT_ORDER
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`zero_phase` of x (N, ...) and its first two central differences, each contiguous
    segment of t (:func:`.edges.segments`) on its own; a segment too short to filter
    (at most 3 (order + 1) ticks, filtfilt's padding) is left as it is (its ticks are edges)."""
    x = np.asarray(x, float)
    xf, dx, ddx = np.empty_like(x), np.zeros_like(x), np.zeros_like(x)
    for s in segments(t, Ts):
        if s.stop - s.start <= 3 * (order + 1):
            xf[s] = x[s]
            continue
        xf[s] = zero_phase(x[s], Ts, cutoff, order)
        dx[s] = np.gradient(xf[s], Ts, axis=0)
        ddx[s] = np.gradient(dx[s], Ts, axis=0)
    return xf, dx, ddx


def id_states(
    log: SeaLog,
    *,
    cutoff: float = DEFAULT_CUTOFF_HZ,
    edge_s: float | None = None,
) -> IdStates:
    """Filtered q, q̇, q̈, θ, θ̇, θ̈ and τ_m of a log (see the module docstring).

    The logged τ_m[k] is held over [t_k, t_k + Ts) (the simulator's and a real drive's zero-
    order hold); its value centred on t_k is (τ_m[k-1] + τ_m[k]) / 2, which is filtered.
    ``edge_s`` [s]: dropped at each end of every contiguous stretch (default: the filter's
    :func:`.edges.settling_time`).

    Raises:
        IdentificationError: fewer than 0.5 s of samples left after dropping the edges.
    """
    Ts = log.Ts
    settle = settling_time(cutoff, DEFAULT_ORDER) if edge_s is None else float(edge_s)
    keep = usable_samples(log.t, Ts, settle)
    if np.count_nonzero(keep.use) < int(0.5 / Ts):
        raise IdentificationError(
            f"the log has {log.n_ticks} ticks ({log.duration:.2f} s, {keep.n_segments} "
            f"contiguous stretch(es)); identification needs at least 0.5 s beyond {settle:.2f} s "
            "at each end of every stretch"
        )
    q, dq, ddq = zero_phase_states(log.q, log.t, Ts, cutoff)
    th, dth, ddth = zero_phase_states(log.theta, log.t, Ts, cutoff)
    tau_c = log.tau_m.copy()
    tau_c[1:] = 0.5 * (log.tau_m[1:] + log.tau_m[:-1])
    tau, _, _ = zero_phase_states(tau_c, log.t, Ts, cutoff)
    u = keep.use
    return IdStates(
        log.t[u], q[u], dq[u], ddq[u], th[u], dth[u], ddth[u], tau[u], float(cutoff),
        n_dropped=int(np.count_nonzero(~u)),
    )  # fmt: skip
