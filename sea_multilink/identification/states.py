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
the rig's link mode (4.3 Hz), below the arm modes; ``edge_s`` [s] at each end of the log is
dropped by the callers (filtfilt's start-up transient).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from sea_multilink.errors import IdentificationError
from sea_multilink.log import SeaLog

FloatArray = NDArray[np.float64]

DEFAULT_CUTOFF_HZ = 10.0
DEFAULT_ORDER = 4
DEFAULT_EDGE_S = 0.2


@dataclass(frozen=True)
class IdStates:
    """Filtered signals of a log, (N, n) each, with the edges dropped.

    Attributes:
        t [s]; q, dq, ddq [rad, rad/s, rad/s²]; theta, dtheta, ddtheta (motor, link side);
        tau_m: motor torque [N·m] (re-centred on the ticks, see :func:`id_states`);
        cutoff: the filter's cutoff [Hz].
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


def id_states(
    log: SeaLog,
    *,
    cutoff: float = DEFAULT_CUTOFF_HZ,
    edge_s: float = DEFAULT_EDGE_S,
) -> IdStates:
    """Filtered q, q̇, q̈, θ, θ̇, θ̈ and τ_m of a log (see the module docstring).

    The logged τ_m[k] is held over [t_k, t_k + Ts) (the simulator's and a real drive's zero-
    order hold); its value centred on t_k is (τ_m[k-1] + τ_m[k]) / 2, which is filtered.

    Raises:
        IdentificationError: the log is shorter than twice ``edge_s`` plus 1 s.
    """
    Ts = log.Ts
    edge = round(edge_s / Ts)
    if log.n_ticks < 2 * edge + int(1.0 / Ts):
        raise IdentificationError(
            f"the log has {log.n_ticks} ticks ({log.duration:.2f} s); identification needs at "
            f"least {2 * edge_s + 1.0:.1f} s"
        )
    q = zero_phase(log.q, Ts, cutoff)
    th = zero_phase(log.theta, Ts, cutoff)
    tau_c = log.tau_m.copy()
    tau_c[1:] = 0.5 * (log.tau_m[1:] + log.tau_m[:-1])
    tau = zero_phase(tau_c, Ts, cutoff)
    dq = np.gradient(q, Ts, axis=0)
    ddq = np.gradient(dq, Ts, axis=0)
    dth = np.gradient(th, Ts, axis=0)
    ddth = np.gradient(dth, Ts, axis=0)
    sl = slice(edge, log.n_ticks - edge)
    return IdStates(
        log.t[sl], q[sl], dq[sl], ddq[sl], th[sl], dth[sl], ddth[sl], tau[sl], float(cutoff)
    )
