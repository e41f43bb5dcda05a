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

The link regressor (issue 11): Y(q, q̇, q̈) is nonlinear in the states, so Y(filter(x)) is
not filter(Y(x)); since the link model is linear in its parameters, ``id_states`` can evaluate
Y on the unfiltered five-point-difference states and filter its columns like the torque
(``link_regressor``, ``IdStates.Y_link``: what ``identify`` does; docs/identification.md, "The
link regressor after the filter", measures both).

Edges and gaps (issue 11, part 0): a log that starts or stops in motion, or has a dropout
(ticks missing from the log's times, or an empty q, θ or τ_m cell), makes the zero-phase
filter and the two differentiations ring there. Each contiguous stretch of each signal
(:func:`edges.runs`: split at gaps in t and at empty cells) is filtered on its own, and the
samples within the filter's settling time of either end of a stretch are left out and
counted (:func:`edges.usable_samples`, the rule calibration uses too; ``IdStates.n_edge``,
``n_missing``, ``n_empty``, ``n_near_empty``, ``n_left_out_joint``; which empty cell cuts
which joint: :func:`id_states`): :func:`edges.settling_time` of the
4th-order Butterworth, 0.48 s at 10 Hz (its slowest pole, |Re p| = 24 1/s, decayed to 1e-5).
Measured on arm3 cut to start and end mid-swing (``benchmarks/bench_identification.py``,
docs/identification.md): the error of q̈ against the uncut log's, as a share of q̈'s RMS, is
up to 15 % at 0.2 s from a cut (the edge of version 0.1), 1.4 % at 0.3 s, 0.1 % at 0.4 s and
0.008 % at 0.5 s (it falls about 3.5x per 50 ms).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from sea_multilink.errors import IdentificationError
from sea_multilink.identification import edges
from sea_multilink.log import SeaLog, gap_report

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
        spike of an encoder (``encoder_steps`` of :func:`id_states`); edge_s: [s];
        n_empty: ticks with an empty q cell (of any joint); n_near_empty: ticks within
        ``edge_s`` of one (both left out of every row); n_left_out_joint: per joint, the rows
        at which its θ-, τ_m- and τ_sp-derived values are NaN (an empty θ_j or τ_m,j cell or
        within ``edge_s`` of one: out of joint j's motor side and link row only); Y_link:
        the link regressor evaluated on the wideband states and then filtered (N, n, p)
        (``link_regressor`` of :func:`id_states`), else None; t_log, dtheta_log: the log's
        tick times [s] (M,) and the filtered θ̇ [rad/s] (M, n) at *every* tick, the ones left
        out too (NaN where joint j's θ is not filtered: an empty cell, a run too short): where the
        motor was slow, for the stick margin of :func:`.motor_dynamics.sliding_samples`
        (a motor that sticks just inside an edge's settling time still taints the rows
        beyond it).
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
    t_log: FloatArray
    dtheta_log: FloatArray
    cutoff: float
    n_edge: int = 0
    n_missing: int = 0
    n_spike: int = 0
    edge_s: float = 0.0
    n_empty: int = 0
    n_near_empty: int = 0
    n_left_out_joint: tuple[int, ...] = ()
    Y_link: FloatArray | None = None

    def tau_sp(self, K: FloatArray) -> FloatArray:
        """Spring torque K (θ - q) [N·m] (Eq. 3) of the filtered angles (NaN where joint j's
        θ is left out, ``n_left_out_joint``)."""
        return np.asarray(K, float) * (self.theta - self.q)


def zero_phase(x: FloatArray, Ts: float, cutoff: float, order: int = DEFAULT_ORDER) -> FloatArray:
    """Butterworth low-pass run forwards and backwards along axis 0 (``filtfilt``)."""
    if not 0 < cutoff < 0.5 / Ts:
        raise IdentificationError(
            f"filter cutoff {cutoff} Hz must be in (0, {0.5 / Ts:g}) Hz (Nyquist at Ts = {Ts} s)"
        )
    b, a = signal.butter(order, cutoff, fs=1.0 / Ts)
    return np.asarray(signal.filtfilt(b, a, np.asarray(x, float), axis=0), dtype=np.float64)


def _column_groups(finite: NDArray[np.bool_]) -> list[tuple[list[int], NDArray[np.bool_]]]:
    """The columns of an (N, c) mask grouped by identical patterns (one group, one set of
    runs to filter, in the common case of no empty cell)."""
    groups: dict[bytes, list[int]] = {}
    for c in range(finite.shape[1]):
        groups.setdefault(finite[:, c].tobytes(), []).append(c)
    return [(cols, finite[:, cols[0]]) for cols in groups.values()]


def zero_phase_segments(
    x: FloatArray, t: FloatArray, Ts: float, cutoff: float, order: int = DEFAULT_ORDER
) -> FloatArray:
    """:func:`zero_phase` of x (N, ...) along axis 0, each contiguous run of each column on
    its own: the segments of t (:func:`sea_multilink.identification.edges.segments`) split
    further at every NaN (an empty cell: :func:`edges.runs`), which stays NaN; a run too short
    to filter (at most 3 (order + 1) ticks, filtfilt's padding) is left as it is (its ticks
    are edges)."""
    x = np.asarray(x, float)
    flat = x.reshape(len(x), -1)
    out = flat.copy()
    for cols, finite in _column_groups(np.isfinite(flat)):
        for s in edges.runs(t, Ts, finite):
            if s.stop - s.start > 3 * (order + 1):
                out[s, cols] = zero_phase(flat[s][:, cols], Ts, cutoff, order)
    return out.reshape(x.shape)


def wideband_states(
    x: FloatArray, t: FloatArray, Ts: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """x (N, ...) and its first two derivatives by five-point central differences (fourth
    order: (x[k-2] - 8 x[k-1] + 8 x[k+1] - x[k+2]) / (12 Ts) and (-x[k-2] + 16 x[k-1]
    - 30 x[k] + 16 x[k+1] - x[k+2]) / (12 Ts²); three-point ones next to the ends, the end
    ticks repeat their neighbour's), unfiltered, each contiguous run of each column on its
    own (:func:`edges.runs`: split at gaps in t and at NaN, whose derivatives are NaN; a run
    of fewer than 5 ticks keeps zero derivatives).

    For a model that is *nonlinear* in the states (the accelerometer's ω × (ω × p),
    R(q)ᵀ g, the link regressor Y(q, q̇, q̈)): evaluated on these and filtered afterwards by
    :func:`zero_phase`, as the readings are, the model output and the readings go through the
    same linear filter; the model evaluated on zero-phase *filtered* states is not the
    filtered model (filter(h(x)) ≠ h(filter(x)) wherever x carries content near or above the
    cutoff, the springs' ringing; docs/identification.md, "The filter goes after the model").
    The differences must then be accurate in the elastic modes' band, since the outer sensors
    see the upstream joints' q̈ through lever arms of up to a metre: the gain of the
    five-point second difference is within 6e-6 of ω² at 12 Hz and 2 ms (``numpy.gradient``
    applied twice: 0.8 % off, 0.2 % for the three-point difference), and what it
    amplifies more (the encoders' quantisation at high frequency) the filter after it
    removes: below the cutoff every second difference has the gain ω²."""
    x = np.asarray(x, float)
    flat = x.reshape(len(x), -1)
    fin = np.isfinite(flat)
    dx = np.where(fin, 0.0, np.nan)
    ddx = dx.copy()
    for cols, finite in _column_groups(fin):
        for s in edges.runs(t, Ts, finite):
            if s.stop - s.start < 5:
                continue
            v = flat[s][:, cols]
            d1, d2 = np.empty_like(v), np.empty_like(v)
            d1[2:-2] = (v[:-4] - 8.0 * v[1:-3] + 8.0 * v[3:-1] - v[4:]) / (12.0 * Ts)
            d2[2:-2] = (-v[:-4] + 16.0 * v[1:-3] - 30.0 * v[2:-2] + 16.0 * v[3:-1] - v[4:]) / (
                12.0 * Ts**2
            )
            for k in (1, len(v) - 2):
                d1[k] = (v[k + 1] - v[k - 1]) / (2.0 * Ts)
                d2[k] = (v[k + 1] - 2.0 * v[k] + v[k - 1]) / Ts**2
            d1[0], d1[-1], d2[0], d2[-1] = d1[1], d1[-2], d2[1], d2[-2]
            dx[s, cols], ddx[s, cols] = d1, d2
    return x.copy(), dx.reshape(x.shape), ddx.reshape(x.shape)


def _filtered_states(
    x: FloatArray, t: FloatArray, Ts: float, cutoff: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`zero_phase_segments` of x (N, c) and its first two central differences
    (``numpy.gradient``) within each run; NaN outside the runs long enough to filter."""
    xf = np.full_like(x, np.nan)
    dx, ddx = xf.copy(), xf.copy()
    for cols, finite in _column_groups(np.isfinite(x)):
        for s in edges.runs(t, Ts, finite):
            if s.stop - s.start > 3 * (DEFAULT_ORDER + 1):
                v = zero_phase(x[s][:, cols], Ts, cutoff)
                d = np.gradient(v, Ts, axis=0)
                xf[s, cols], dx[s, cols], ddx[s, cols] = v, d, np.gradient(d, Ts, axis=0)
    return xf, dx, ddx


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
    link_regressor: Callable[[FloatArray, FloatArray, FloatArray], FloatArray] | None = None,
) -> IdStates:
    """Filtered q, q̇, q̈, θ, θ̇, θ̈ and τ_m of a log (see the module docstring).

    The logged τ_m[k] is held over [t_k, t_k + Ts) (the simulator's and a real drive's zero-
    order hold); its value centred on t_k is (τ_m[k-1] + τ_m[k]) / 2, which is filtered.
    Gaps in time (ticks missing from ``log.t``) split the log into stretches, and so does an
    empty cell (NaN): each stretch of a signal is filtered alone, and the samples within
    ``edge_s`` [s] of a stretch's ends are left out and counted. Default ``edge_s``: the
    filter's settling time (:func:`~sea_multilink.identification.edges.settling_time` at
    ``cutoff``).

    Which empty cell cuts what (docs/identification.md, "Empty cells"): the rows are the ticks
    at which the q of *every* joint is usable (the link model Y(q, q̇, q̈) of each joint needs
    them all, and τ_sp of joint j needs q_j), so an empty q cell of any joint cuts every joint
    there (``n_empty``, ``n_near_empty``). An empty θ_j or τ_m,j cell cuts joint j alone: on
    the rows, its θ-, τ_m- and τ_sp-derived values are NaN within ``edge_s`` of it
    (``n_left_out_joint``), which leaves them out of joint j's motor side and of joint j's row
    of the link side, while the other joints keep those ticks.

    ``encoder_steps``: the (link, motor) encoders' quantisation steps [rad], (n,) each. Given,
    a spike of either encoder (a glitching sample, :func:`.edges.find_spikes`) is
    interpolated through before filtering, and that tick is left out and counted
    (``n_spike``): unfiltered, one 0.05 rad glitch moved a J_m of rot3 by 4 % and made a K
    unidentifiable. None: no spike search (without the steps the quantisation would pass
    for spikes).

    ``link_regressor``: Y(q, q̇, q̈) of M states (M, n) each, returning (M, n, p) (or (M, p)
    for n = 1): evaluated on the unfiltered five-point-difference states
    (:func:`wideband_states`) and then filtered column by column like the torque
    (``IdStates.Y_link``): the link model is linear in its parameters, so filter(Y(x)) β is
    the filtered torque exactly, where Y(filter(x)) β is not (docs/identification.md,
    "The link regressor after the filter").

    Raises:
        IdentificationError: fewer than 1 s of samples are left.
    """
    Ts = log.Ts
    if edge_s is None:
        edge_s = edges.settling_time(cutoff, DEFAULT_ORDER)
    q_log, th_log = log.q, log.theta  # NaN: an empty cell
    spike = np.zeros(log.n_ticks, bool)
    if encoder_steps is not None:
        link_step, motor_step = encoder_steps
        spike_q = edges.spikes_in_log(log.t, q_log, Ts, noise=0.0, resolution=link_step)
        spike_th = edges.spikes_in_log(log.t, th_log, Ts, noise=0.0, resolution=motor_step)
        q_log = edges.interpolate_over(q_log, spike_q)
        th_log = edges.interpolate_over(th_log, spike_th)
        spike = spike_q | spike_th
    tau_c = log.tau_m.copy()
    for seg in edges.segments(log.t, Ts):  # centred within each stretch (NaN stays NaN)
        a, b = seg.start, seg.stop
        tau_c[a + 1 : b] = 0.5 * (log.tau_m[a + 1 : b] + log.tau_m[a : b - 1])
    q_empty = ~np.all(np.isfinite(q_log), axis=1)
    usable = edges.usable_samples(log.t, Ts, edge_s, spike=spike, empty=q_empty)
    keep = usable.use
    n_missing = edges.missing_ticks(log.t, Ts)
    if np.count_nonzero(keep) < int(1.0 / Ts):
        raise IdentificationError(
            f"the log has {log.n_ticks} ticks ({log.duration:.2f} s, {n_missing} missing in "
            f"gaps, {usable.n_empty} with an empty q cell); identification needs at least 1 s "
            f"of samples further than {edge_s:.2f} s from the log's ends, from gaps and from "
            "empty q cells (the filter rings there); usable: "
            f"{np.count_nonzero(keep) * Ts:.2f} s"
            + "".join(
                f"; {s.describe()}"
                for c, s in gap_report(log).longest.items()
                if c.startswith("q.")
            )
        )
    n = log.q.shape[1]
    joint_ok = np.empty((log.n_ticks, n), bool)
    for j in range(n):
        empty_j = ~(np.isfinite(th_log[:, j]) & np.isfinite(tau_c[:, j]))
        joint_ok[:, j] = edges.usable_samples(log.t, Ts, edge_s, spike=spike, empty=empty_j).use
    q, dq, ddq = _filtered_states(q_log, log.t, Ts, cutoff)
    th, dth, ddth = _filtered_states(th_log, log.t, Ts, cutoff)
    tau_f = zero_phase_segments(tau_c, log.t, Ts, cutoff)
    sgn = zero_phase_segments(np.sign(dth), log.t, Ts, cutoff)
    motor = [np.where(joint_ok, v, np.nan)[keep] for v in (th, dth, ddth, tau_f, sgn)]
    Y = None
    if link_regressor is not None:
        qw, dqw, ddqw = wideband_states(q_log, log.t, Ts)
        rows = ~q_empty
        Yr = np.asarray(link_regressor(qw[rows], dqw[rows], ddqw[rows]), float)
        Yr = Yr.reshape(len(Yr), n, -1)
        Yf = np.full((log.n_ticks, *Yr.shape[1:]), np.nan)
        Yf[rows] = Yr
        moving = np.any(Yr != 0.0, axis=0)  # a column that is zero stays zero: not filtered
        Yf[:, moving] = zero_phase_segments(Yf[:, moving], log.t, Ts, cutoff)
        Yf[:, ~moving] = 0.0
        Y = Yf[keep]
    th_k, dth_k, ddth_k, tau_k, sgn_k = motor
    return IdStates(
        log.t[keep],
        q[keep],
        dq[keep],
        ddq[keep],
        th_k,
        dth_k,
        ddth_k,
        tau_k,
        sgn_k,
        t_log=np.asarray(log.t, float),
        dtheta_log=dth,
        cutoff=float(cutoff),
        n_edge=usable.n_edge,
        n_missing=n_missing,
        n_spike=usable.n_spike,
        edge_s=float(edge_s),
        n_empty=usable.n_empty,
        n_near_empty=usable.n_near_empty,
        n_left_out_joint=tuple(int(np.count_nonzero(keep & ~joint_ok[:, j])) for j in range(n)),
        Y_link=Y,
    )
