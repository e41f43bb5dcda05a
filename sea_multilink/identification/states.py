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

Edges and gaps (issue 11, part 0): a log that starts or stops in motion, or has a dropout
(ticks missing from the log's times), makes the zero-phase filter and the two differentiations
ring there. Each contiguous stretch of complete rows (:func:`edges.segments`) is filtered on
its own, and the samples within the filter's settling time of either end of a stretch are
left out and counted (:func:`edges.usable_samples`, the rule calibration uses too;
``IdStates.n_edge``, ``IdStates.n_missing``): :func:`edges.settling_time` of the
4th-order Butterworth, 0.48 s at 10 Hz (its slowest pole, |Re p| = 24 1/s, decayed to 1e-5).
Measured on arm3 cut to start and end mid-swing (``benchmarks/bench_identification.py``,
docs/identification.md): the error of q̈ against the uncut log's, as a share of q̈'s RMS, is
up to 15 % at 0.2 s from a cut (the edge of version 0.1), 1.4 % at 0.3 s, 0.1 % at 0.4 s and
0.008 % at 0.5 s (it falls about 3.5x per 50 ms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from sea_multilink.errors import IdentificationError
from sea_multilink.identification import edges
from sea_multilink.log import SeaLog

FloatArray = NDArray[np.float64]

DEFAULT_CUTOFF_HZ = 10.0
DEFAULT_ORDER = 4


@dataclass(frozen=True)
class IdStates:
    """Filtered signals of a log, (N, n) each, the samples near edges and gaps left out.

    Attributes:
        t [s] (not evenly spaced across a gap); q, dq, ddq [rad, rad/s, rad/s²]; theta,
        dtheta, ddtheta (motor, link side); tau_m: motor torque [N·m] (re-centred on the
        ticks, see :func:`id_states`); sgn_dtheta: sign(θ̇) through the same filter (the
        Coulomb column of Eq. 7, :mod:`.motor_dynamics`); cutoff: the filter's cutoff [Hz];
        n_edge: rows left out within ``edge_s`` of an end of the log or of a gap;
        n_missing: ticks missing in the log's time gaps; n_spike: ticks left out for a
        spike of an encoder (``encoder_steps`` of :func:`id_states`); edge_s: [s].
    """

    t: FloatArray
    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    theta: FloatArray
    dtheta: FloatArray
    ddtheta: FloatArray
    tau_m: FloatArray
    sgn_dtheta: FloatArray
    cutoff: float
    n_edge: int = 0
    n_missing: int = 0
    n_spike: int = 0
    edge_s: float = 0.0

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


def zero_phase_segments(
    x: FloatArray, t: FloatArray, Ts: float, cutoff: float, order: int = DEFAULT_ORDER
) -> FloatArray:
    """:func:`zero_phase` of x (N, ...) along axis 0, each contiguous segment of t
    (:func:`sea_multilink.identification.edges.segments`) on its own; a segment too short to
    filter (at most 3 (order + 1) ticks, filtfilt's padding) is left as it is (its ticks are
    edges)."""
    x = np.asarray(x, float)
    xf = x.copy()
    for s in edges.segments(t, Ts):
        if s.stop - s.start > 3 * (order + 1):
            xf[s] = zero_phase(x[s], Ts, cutoff, order)
    return xf


def wideband_states(
    x: FloatArray, t: FloatArray, Ts: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """x (N, ...) and its first two derivatives by five-point central differences (fourth
    order: (x[k-2] - 8 x[k-1] + 8 x[k+1] - x[k+2]) / (12 Ts) and (-x[k-2] + 16 x[k-1]
    - 30 x[k] + 16 x[k+1] - x[k+2]) / (12 Ts²); three-point ones next to the ends, the end
    ticks repeat their neighbour's), unfiltered, each contiguous segment of t on its own (a
    segment of fewer than 5 ticks keeps zero derivatives).

    For a model that is *nonlinear* in the states (the accelerometer's ω × (ω × p),
    R(q)ᵀ g): evaluated on these and filtered afterwards by :func:`zero_phase`, as the
    readings are, the model output and the readings go through the same linear filter;
    the model evaluated on zero-phase *filtered* states is not the filtered model
    (filter(h(x)) ≠ h(filter(x)) wherever x carries content near or above the cutoff, the
    springs' ringing; docs/identification.md, "The filter goes after the model"). The
    differences must then be accurate in the elastic modes' band, since the outer sensors
    see the upstream joints' q̈ through lever arms of up to a metre: the gain of the
    five-point second difference is within 6e-6 of ω² at 12 Hz and 2 ms (``numpy.gradient``
    applied twice: 0.8 % off, 0.2 % for the three-point difference), and what it
    amplifies more (the encoders' quantisation at high frequency) the filter after it
    removes: below the cutoff every second difference has the gain ω²."""
    x = np.asarray(x, float)
    dx, ddx = np.zeros_like(x), np.zeros_like(x)
    for s in edges.segments(t, Ts):
        if s.stop - s.start < 5:
            continue
        v = x[s]
        d1, d2 = np.empty_like(v), np.empty_like(v)
        d1[2:-2] = (v[:-4] - 8.0 * v[1:-3] + 8.0 * v[3:-1] - v[4:]) / (12.0 * Ts)
        d2[2:-2] = (-v[:-4] + 16.0 * v[1:-3] - 30.0 * v[2:-2] + 16.0 * v[3:-1] - v[4:]) / (
            12.0 * Ts**2
        )
        for k in (1, len(v) - 2):
            d1[k] = (v[k + 1] - v[k - 1]) / (2.0 * Ts)
            d2[k] = (v[k + 1] - 2.0 * v[k] + v[k - 1]) / Ts**2
        d1[0], d1[-1], d2[0], d2[-1] = d1[1], d1[-2], d2[1], d2[-2]
        dx[s], ddx[s] = d1, d2
    return x.copy(), dx, ddx


def noise_gain(Ts: float, cutoff: float, order: int = DEFAULT_ORDER) -> float:
    """RMS of :func:`zero_phase`'s output for white noise of unit RMS: the root of the sum
    of its squared impulse response (about sqrt(2 f_c Ts) times a shape factor)."""
    x = np.zeros(int(20.0 / (cutoff * Ts)) + 1)
    x[len(x) // 2] = 1.0
    return float(np.linalg.norm(zero_phase(x, Ts, cutoff, order)))


def id_states(
    log: SeaLog,
    *,
    cutoff: float = DEFAULT_CUTOFF_HZ,
    edge_s: float | None = None,
    encoder_steps: tuple[FloatArray, FloatArray] | None = None,
) -> IdStates:
    """Filtered q, q̇, q̈, θ, θ̇, θ̈ and τ_m of a log (see the module docstring).

    The logged τ_m[k] is held over [t_k, t_k + Ts) (the simulator's and a real drive's zero-
    order hold); its value centred on t_k is (τ_m[k-1] + τ_m[k]) / 2, which is filtered.
    Gaps in time (ticks missing from ``log.t``) split the log into stretches,
    each filtered alone; samples within ``edge_s`` [s] of a stretch's ends are left out and
    counted. Default ``edge_s``: the filter's settling time
    (:func:`~sea_multilink.identification.edges.settling_time` at ``cutoff``).

    ``encoder_steps``: the (link, motor) encoders' quantisation steps [rad], (n,) each. Given,
    a spike of either encoder (a glitching sample, :func:`.edges.find_spikes`) is
    interpolated through before filtering, and that tick is left out and counted
    (``n_spike``): unfiltered, one 0.05 rad glitch moved a J_m of rot3 by 4 % and made a K
    unidentifiable. None: no spike search (without the steps the quantisation would pass
    for spikes).

    Raises:
        IdentificationError: fewer than 1 s of samples are left.
    """
    Ts = log.Ts
    if edge_s is None:
        edge_s = edges.settling_time(cutoff, DEFAULT_ORDER)
    # SeaLog's q, θ, τ_m are finite: a dropout is a time gap
    q_log, th_log = log.q, log.theta
    spike = np.zeros(log.n_ticks, bool)
    if encoder_steps is not None:
        link_step, motor_step = encoder_steps
        spike_q = edges.spikes_in_log(log.t, q_log, Ts, noise=0.0, resolution=link_step)
        spike_th = edges.spikes_in_log(log.t, th_log, Ts, noise=0.0, resolution=motor_step)
        q_log = edges.interpolate_over(q_log, spike_q)
        th_log = edges.interpolate_over(th_log, spike_th)
        spike = spike_q | spike_th
    usable = edges.usable_samples(log.t, Ts, edge_s, spike=spike)
    keep = usable.use
    n_missing = edges.missing_ticks(log.t, Ts)
    if np.count_nonzero(keep) < int(1.0 / Ts):
        raise IdentificationError(
            f"the log has {log.n_ticks} ticks ({log.duration:.2f} s, {n_missing} missing in "
            f"gaps); identification needs at least 1 s of samples further than "
            f"{edge_s:.2f} s from the log's ends and from gaps (the filter rings there)"
        )
    n = log.q.shape[1]
    out = np.full((9, log.n_ticks, n), np.nan)
    for seg in edges.segments(log.t, Ts):
        a, b = seg.start, seg.stop
        if not keep[a:b].any():
            continue
        q = zero_phase(q_log[a:b], Ts, cutoff)
        th = zero_phase(th_log[a:b], Ts, cutoff)
        tau_c = log.tau_m[a:b].copy()
        tau_c[1:] = 0.5 * (log.tau_m[a + 1 : b] + log.tau_m[a : b - 1])
        dq = np.gradient(q, Ts, axis=0)
        dth = np.gradient(th, Ts, axis=0)
        out[:, a:b] = [
            q, dq, np.gradient(dq, Ts, axis=0), th, dth, np.gradient(dth, Ts, axis=0),
            zero_phase(tau_c, Ts, cutoff), zero_phase(np.sign(dth), Ts, cutoff),
            np.broadcast_to(log.t[a:b, None], q.shape),
        ]  # fmt: skip
    o = out[:, keep]
    return IdStates(
        o[8][:, 0],
        o[0],
        o[1],
        o[2],
        o[3],
        o[4],
        o[5],
        o[6],
        o[7],
        cutoff=float(cutoff),
        n_edge=usable.n_edge,
        n_missing=n_missing,
        n_spike=usable.n_spike,
        edge_s=float(edge_s),
    )
