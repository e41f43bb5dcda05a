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

This module only decides; it filters nothing. Callers (calibration, identification states)
filter each contiguous :func:`segments` separately and keep the samples
:func:`usable_samples` returns, and report its counts. Both take the settling time of their
own filter (calibration's 2nd-order low-pass, identification's 4th-order zero-phase
Butterworth at 10 Hz: 0.48 s), so a user's other cutoff moves the edges with it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Relative size to which the filter's transient must have decayed (module docstring).
DEFAULT_SETTLE_TOL = 1e-5
#: A step in t larger than this many median tick periods is a gap (rows missing).
GAP_FACTOR = 1.5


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


def missing_ticks(t: FloatArray, Ts: float) -> int:
    """Ticks missing in the gaps of t (the steps larger than GAP_FACTOR · Ts), rounded."""
    dt = np.diff(np.asarray(t, float))
    return int(np.sum(np.round(dt[dt > GAP_FACTOR * Ts] / Ts) - 1))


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
        n_edge: ticks within the settling time of either end of the log or of a gap in t.
        n_near_gap: ticks within the settling time of a dropout (a run of missing samples
            longer than ``max_missing`` ticks).
        n_near_saturation: ticks within the settling time of a saturated sample.
        n_segments: contiguous runs of ticks (1 + the number of gaps in t).
        settle_s: the settling time used [s].
    """

    use: BoolArray
    n_missing: int
    n_saturated: int
    n_edge: int
    n_near_gap: int
    n_near_saturation: int
    n_segments: int
    settle_s: float

    def counts(self) -> dict[str, int]:
        """Counts of the ticks left out, by reason (for reports and result files)."""
        return {
            "missing": self.n_missing,
            "saturated": self.n_saturated,
            "edge": self.n_edge,
            "near_gap": self.n_near_gap,
            "near_saturation": self.n_near_saturation,
        }


def usable_samples(
    t: FloatArray,
    Ts: float,
    settle_s: float,
    *,
    missing: BoolArray | None = None,
    saturated: BoolArray | None = None,
    max_missing: int = 1,
) -> UsableSamples:
    """The ticks a zero-phase filter of settling time ``settle_s`` [s] estimates well.

    Left out, in this order of precedence (each tick is counted once): missing samples,
    saturated ones, those within ``settle_s`` of either end of a contiguous segment
    (:func:`segments`), within ``settle_s`` of a dropout (more than ``max_missing``
    consecutive missing samples; shorter runs, e.g. a sensor slower than the tick, are
    interpolated by the caller), and within ``settle_s`` of a saturated sample.

    Args:
        t: tick times [s], (N,). Ts: the nominal tick period [s].
        missing, saturated: (N,) masks (default: none).
    """
    N = len(t)
    missing = np.zeros(N, bool) if missing is None else np.asarray(missing, bool)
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
    bad = missing | saturated
    edge &= ~bad
    near_gap = _dilate(_long_runs(missing, max_missing + 1), k) & ~bad & ~edge
    near_sat = _dilate(saturated, k) & ~bad & ~edge & ~near_gap
    use = ~(bad | edge | near_gap | near_sat)
    return UsableSamples(
        use=use,
        n_missing=int(missing.sum()),
        n_saturated=int(saturated.sum()),
        n_edge=int(edge.sum()),
        n_near_gap=int(near_gap.sum()),
        n_near_saturation=int(near_sat.sum()),
        n_segments=len(segs),
        settle_s=float(settle_s),
    )
