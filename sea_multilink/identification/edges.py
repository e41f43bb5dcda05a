"""Which samples of a zero-phase filtered log can be trusted: the edges of the data.

A zero-phase Butterworth (``scipy.signal.filtfilt``, :mod:`.states`) and the double
differentiation after it ring wherever the signal stops: at both ends of the log, at a gap
(rows missing: a jump in t; or a sensor's dropout, NaN), and around a saturated stretch
(whose clipped values are replaced by interpolation before filtering). A recording that
starts or stops in motion turns that ringing into errors of metres per second squared in
q̈ (measured: up to 24 m/s² at the last sample of a 12 s swing, docs/identification.md).
The ringing decays like the filter's slowest pole, exp(-σ t) with
σ = 2π f_c sin(π / (2 order)) (the Butterworth poles lie on a circle of radius 2π f_c);
:func:`settling_time` is the time it takes to fall by ``tol`` (default 1e-5: 24 m/s² to
0.24 mm/s², far below any accelerometer's noise).

Spikes: one wrong sample (an accelerometer's +30 m/s², an encoder's bit error) is spread by
the zero-phase filter over its whole settling time (measured on tilt3: one +30 m/s² sample made
130 filtered samples outliers and the residual 18x the spec; one 0.05 rad encoder glitch,
148 samples and 11x). :func:`find_spikes` finds such samples *before* filtering, so the
caller interpolates through them (as through a missing sample) and the filter never sees
them. The test is a leave-one-out prediction: each sample against the quadratic fitted by
least squares to its SPIKE_HALF_WIDTH neighbours on either side (exact for any cubic; its
error on a smooth signal is O(h⁴ x⁗), far below an encoder's step at 1 kHz). A sample is a
spike when it misses that prediction by more than a threshold whose Gaussian false-alarm
probability is SPIKE_FALSE_ALARM per sample, on the larger of the spec's noise and the
local noise the data show (a rolling median of the prediction errors, which adapts to
vibration the spec does not know of), plus the worst case of the quantisation. A spike
pulls its neighbours' predictions too, so each cluster of flagged samples is explained by the
smallest set of at most SPIKE_HALF_WIDTH of them without which every other sample fits its
neighbours and each of the set misses them; a cluster no such set explains (an impact, a
step) is left in.

This module only decides; it filters nothing. Callers (calibration, identification states)
filter each contiguous :func:`segments` separately and keep the samples
:func:`usable_samples` returns, and report its counts. Both take the settling time of their
own filter (calibration's 2nd-order low-pass, identification's 4th-order zero-phase
Butterworth at 10 Hz: 0.48 s), so a user's other cutoff moves the edges with it.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage, special

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Relative size to which the filter's transient must have decayed (module docstring).
DEFAULT_SETTLE_TOL = 1e-5
#: A step in t larger than this many median tick periods is a gap (rows missing).
GAP_FACTOR = 1.5
#: Neighbours on either side a sample is predicted from by :func:`find_spikes`; also the
#: longest run of consecutive samples taken for a spike.
SPIKE_HALF_WIDTH = 3
#: Probability that a sample of Gaussian noise (at the threshold's noise level) is taken for
#: a spike: 1e-12 per sample, ~0.01 false spikes in an hour of a 1 kHz 3-axis sensor.
SPIKE_FALSE_ALARM = 1e-12
#: Half-width [samples] of the rolling median that measures the local noise.
SPIKE_SCALE_HALF_WIDTH = 100


def settling_time(cutoff: float, order: int, tol: float = DEFAULT_SETTLE_TOL) -> float:
    """Time [s] for a Butterworth low-pass of ``order`` at ``cutoff`` [Hz] to forget an
    edge: ln(1 / tol) / σ, σ = 2π f_c sin(π / (2 order)) the slowest pole's decay rate."""
    sigma = 2 * math.pi * cutoff * math.sin(math.pi / (2 * order))
    return math.log(1.0 / tol) / sigma


def segments(t: FloatArray, Ts: float) -> list[slice]:
    """Contiguous runs of ticks: split where t jumps by more than GAP_FACTOR · Ts."""
    cut = np.nonzero(np.diff(np.asarray(t, float)) > GAP_FACTOR * Ts)[0] + 1
    bounds = [0, *cut.tolist(), len(t)]
    return [slice(a, b) for a, b in itertools.pairwise(bounds)]


def runs(t: FloatArray, Ts: float, finite: BoolArray) -> list[slice]:
    """Contiguous runs of ticks at which a signal has a sample (``finite`` (N,) True): the
    :func:`segments` of t split further at every tick without one (an empty cell is a gap,
    however short; those ticks belong to no run)."""
    out = []
    for s in segments(t, Ts):
        out += [slice(s.start + r.start, s.start + r.stop) for r in _runs(finite[s])]
    return out


def missing_ticks(t: FloatArray, Ts: float) -> int:
    """Ticks missing in the gaps of t (the steps larger than GAP_FACTOR · Ts), rounded."""
    dt = np.diff(np.asarray(t, float))
    return int(np.sum(np.round(dt[dt > GAP_FACTOR * Ts] / Ts) - 1))


def _loo_weights(offsets: FloatArray) -> FloatArray:
    """Weights w with Σ w_j x(o_j) the value at 0 of the quadratic least-squares fit to the
    samples at ``offsets`` (the sample itself left out): a cubic is predicted exactly when
    the offsets are symmetric."""
    V = np.vander(np.asarray(offsets, float), 3, increasing=True)
    return np.asarray(np.linalg.pinv(V)[0], float)


def find_spikes(
    x: FloatArray,
    *,
    noise: float,
    resolution: float = 0.0,
) -> BoolArray:
    """The spikes of one signal's consecutive samples x (N,) (module docstring).

    Args:
        x: the samples, evenly spaced (:func:`spikes_in_log` passes each run of a sensor's
            consecutive samples on its own); a NaN is neither tested nor predicted from.
        noise: the spec's white-noise standard deviation of a sample. resolution: its
            quantisation step (the thresholds add the worst quantisation error).

    Returns:
        (N,) True at the spikes.
    """
    x = np.asarray(x, float)
    N, m = len(x), SPIKE_HALF_WIDTH
    ok = np.isfinite(x)
    spike = np.zeros(N, bool)
    # the samples whose whole neighbourhood (m on each side) is usable are tested
    full = np.convolve(ok.astype(float), np.ones(2 * m + 1), "same") > 2 * m + 0.5
    full[:m] = False
    full[N - m :] = False
    if not full.any():
        return spike
    offsets = np.r_[np.arange(-m, 0), np.arange(1, m + 1)]
    w = _loo_weights(offsets)
    gain = math.sqrt(1.0 + float(w @ w))  # std of the miss per unit white noise
    xs = np.where(ok, x, 0.0)
    d = np.zeros(N)
    core = slice(m, N - m)
    d[core] = xs[core] - sum(wj * xs[m + o : N - m + o] for wj, o in zip(w, offsets, strict=True))
    # noise level per sample: the larger of the spec's and the local one the misses show
    # (1.4826 · rolling median |miss|, a Gaussian's MAD: robust to the spikes themselves;
    # the untested samples take the median of the tested ones, not a zero that would lower
    # it near the ends and gaps)
    ad = np.abs(d)
    ad[~full] = np.median(ad[full])
    local = 1.4826 * ndimage.median_filter(ad, size=2 * SPIKE_SCALE_HALF_WIDTH + 1, mode="nearest")
    sigma = np.maximum(local / gain, noise)
    z = float(special.ndtri(1.0 - SPIKE_FALSE_ALARM / 2.0))
    quant = 0.5 * resolution

    @functools.cache
    def weights(pattern: tuple[bool, ...]) -> FloatArray:
        return _loo_weights(offsets[list(pattern)])

    def misses(i: int, out: BoolArray) -> bool | None:
        """Whether sample i misses the fit to its neighbours not in ``out`` (None: too
        few of them to tell)."""
        if not full[i]:
            return None
        use = ok[i + offsets] & ~out[i + offsets]
        if use.sum() < 4:
            return None
        wi = weights(tuple(use.tolist()))
        thr = z * sigma[i] * math.sqrt(1.0 + float(wi @ wi)) + quant * (1.0 + np.abs(wi).sum())
        return bool(abs(x[i] - wi @ x[i + offsets[use]]) > thr)

    flag = full & (np.abs(d) > z * sigma * gain + quant * (1.0 + np.abs(w).sum()))
    # each cluster of flags (a spike flags its neighbours too: it pulls their predictions):
    # the smallest set S of at most m samples between its first and last flag such that,
    # without S, every sample of the cluster fits its neighbours and each of S misses them
    for cl in _runs(_dilate(flag, m)):
        f = np.nonzero(flag[cl])[0] + cl.start
        c = list(range(int(f[0]), int(f[-1]) + 1))  # a weak spike inside may go unflagged
        if len(c) > 3 * m:  # a feature of the signal (impact, step): left in
            continue
        found = None
        for r in range(1, m + 1):
            best = math.inf
            for S in itertools.combinations(c, r):
                out = spike.copy()
                out[list(S)] = True
                if not all(misses(i, out) for i in S):
                    continue
                if any(misses(j, out) for j in range(cl.start, cl.stop) if not out[j]):
                    continue
                score = sum(abs(d[i]) for i in S)
                if score < best:
                    best, found = score, S
            if found is not None:
                break
        if found is not None:
            spike[list(found)] = True
    return spike


def spikes_in_log(
    t: FloatArray,
    x: FloatArray,
    Ts: float,
    *,
    noise: float | FloatArray,
    resolution: float | FloatArray = 0.0,
    per_sample: int = 1,
    valid: BoolArray | None = None,
) -> BoolArray:
    """The ticks at which any channel of x (N, c) has a spike (:func:`find_spikes`), each
    channel's samples taken on their own: a sensor slower than the tick (a sample every
    ``per_sample`` ticks, NaN between) is tested on its own samples, and each run of them
    without a gap (in t, or a dropout) on its own.

    Args:
        t: tick times [s] (N,). Ts: the tick period [s]. noise, resolution: per channel
            (c,) or one for all: the spec's white-noise standard deviation and quantisation
            step. valid: (N,) False at ticks never to flag nor use (e.g. saturated).
    """
    x = np.asarray(x, float).reshape(len(t), -1)
    c = x.shape[1]
    noise_c = np.broadcast_to(np.asarray(noise, float), (c,))
    res_c = np.broadcast_to(np.asarray(resolution, float), (c,))
    valid = np.ones(len(t), bool) if valid is None else np.asarray(valid, bool)
    out = np.zeros(len(t), bool)
    for ch in range(c):
        idx = np.nonzero(valid & np.isfinite(x[:, ch]))[0]
        if len(idx) == 0:
            continue
        cut = (
            np.nonzero(
                (np.diff(idx) > GAP_FACTOR * per_sample)
                | (np.diff(t[idx]) > GAP_FACTOR * per_sample * Ts)
            )[0]
            + 1
        )
        for piece in np.split(idx, cut):
            found = find_spikes(x[piece, ch], noise=float(noise_c[ch]), resolution=float(res_c[ch]))
            out[piece[found]] = True
    return out


def interpolate_over(x: FloatArray, bad: BoolArray) -> FloatArray:
    """x (N, c) with the samples at the ``bad`` ticks replaced by linear interpolation in
    the tick index between the good ones (NaN stays NaN; a copy)."""
    x = np.array(x, float)
    if not bad.any():
        return x
    x2 = x.reshape(len(x), -1)
    for ch in range(x2.shape[1]):
        good = ~bad & np.isfinite(x2[:, ch])
        if good.sum() >= 2:
            fix = bad & np.isfinite(x2[:, ch])
            x2[fix, ch] = np.interp(np.nonzero(fix)[0], np.nonzero(good)[0], x2[good, ch])
    return x


def index_runs(mask: BoolArray) -> list[slice]:
    """The runs of consecutive True samples of ``mask`` (N,), whatever the times."""
    return _runs(mask)


def _runs(mask: BoolArray) -> list[slice]:
    """The runs of True samples of ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, stops = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]
    return [slice(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


def _dilate(mask: BoolArray, k: int) -> BoolArray:
    """True within k samples of a True sample (k >= 0)."""
    if k <= 0 or not mask.any():
        return mask.copy()
    return np.convolve(mask.astype(float), np.ones(2 * k + 1), "same") > 0.5


def _long_runs(mask: BoolArray, min_len: int) -> BoolArray:
    """The True runs of ``mask`` of at least ``min_len`` samples."""
    out = np.zeros_like(mask)
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, stops = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]
    for a, b in zip(starts, stops, strict=True):
        if b - a >= min_len:
            out[a:b] = True
    return out


@dataclass(frozen=True)
class UsableSamples:
    """Which ticks to use, and why the others are left out (counts add up to the log's N).

    Attributes:
        use: (N,) True for a tick to use.
        n_missing: ticks without a sample (NaN) of the signal.
        n_saturated: ticks with a saturated sample.
        n_spike: ticks with a spike (:func:`find_spikes`) in one of the signals: the sample
            itself is left out (the caller interpolates through it before filtering), its
            neighbours are kept.
        n_edge: ticks within the settling time of either end of the log or of a gap in t.
        n_near_gap: ticks within the settling time of a dropout (a run of missing samples
            longer than ``max_missing`` ticks).
        n_near_saturation: ticks within the settling time of a saturated sample.
        n_empty: ticks at which a signal the fit needs besides the sensor (an encoder, the
            motor torque) has an empty cell: a gap however short (the caller's filters split
            there, :func:`runs`).
        n_near_empty: ticks within the settling time of an empty cell.
        n_segments: contiguous runs of ticks (1 + the number of gaps in t).
        settle_s: the settling time used [s].
    """

    use: BoolArray
    n_missing: int
    n_saturated: int
    n_spike: int
    n_edge: int
    n_near_gap: int
    n_near_saturation: int
    n_segments: int
    settle_s: float
    n_empty: int = 0
    n_near_empty: int = 0

    def counts(self) -> dict[str, int]:
        """Counts of the ticks left out, by reason (for reports and result files)."""
        return {
            "missing": self.n_missing,
            "saturated": self.n_saturated,
            "spike": self.n_spike,
            "edge": self.n_edge,
            "near_gap": self.n_near_gap,
            "near_saturation": self.n_near_saturation,
            "empty": self.n_empty,
            "near_empty": self.n_near_empty,
        }


def usable_samples(
    t: FloatArray,
    Ts: float,
    settle_s: float,
    *,
    missing: BoolArray | None = None,
    saturated: BoolArray | None = None,
    spike: BoolArray | None = None,
    max_missing: int = 1,
    empty: BoolArray | None = None,
) -> UsableSamples:
    """The ticks a zero-phase filter of settling time ``settle_s`` [s] estimates well.

    Left out, in this order of precedence (each tick is counted once): missing samples,
    saturated ones, spikes (the samples alone: the caller interpolates through them), those
    within ``settle_s`` of either end of a contiguous segment (:func:`segments`), within
    ``settle_s`` of a dropout (more than ``max_missing`` consecutive missing samples; shorter
    runs, e.g. a sensor slower than the tick, are interpolated by the caller), and within
    ``settle_s`` of a saturated sample. ``empty`` (ticks at which another signal the fit
    needs has no sample: an empty encoder or torque cell) is a gap however short: those ticks
    and the ones within ``settle_s`` of them are left out and counted apart (``n_empty``,
    ``n_near_empty``; after the sensor's own reasons, before the edges).

    Args:
        t: tick times [s], (N,). Ts: the nominal tick period [s].
        missing, saturated, spike, empty: (N,) masks (default: none).
    """
    N = len(t)
    missing = np.zeros(N, bool) if missing is None else np.asarray(missing, bool)
    empty = (np.zeros(N, bool) if empty is None else np.asarray(empty, bool)) & ~missing
    saturated = (np.zeros(N, bool) if saturated is None else np.asarray(saturated, bool)) & (
        ~missing
    )
    k = math.ceil(settle_s / Ts)
    edge = np.zeros(N, bool)
    segs = segments(t, Ts)
    for s in segs:
        a, b = s.start, s.stop
        edge[a : min(b, a + k)] = True
        edge[max(a, b - k) : b] = True
    saturated &= ~empty
    spike = (np.zeros(N, bool) if spike is None else np.asarray(spike, bool)) & ~(
        missing | saturated | empty
    )
    bad = missing | empty | saturated | spike
    edge &= ~bad
    near_gap = _dilate(_long_runs(missing, max_missing + 1), k) & ~bad & ~edge
    near_empty = _dilate(empty, k) & ~bad & ~edge & ~near_gap
    near_sat = _dilate(saturated, k) & ~bad & ~edge & ~near_gap & ~near_empty
    use = ~(bad | edge | near_gap | near_empty | near_sat)
    return UsableSamples(
        use=use,
        n_missing=int(missing.sum()),
        n_saturated=int(saturated.sum()),
        n_spike=int(spike.sum()),
        n_edge=int(edge.sum()),
        n_near_gap=int(near_gap.sum()),
        n_near_saturation=int(near_sat.sum()),
        n_segments=len(segs),
        settle_s=float(settle_s),
        n_empty=int(empty.sum()),
        n_near_empty=int(near_empty.sum()),
    )
