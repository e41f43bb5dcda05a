"""Samples with their own time stamps onto the control grid t_k = t_0 + k·Ts.

The rule is the log format's multi-rate rule (docs/log-format.md, docs/import.md): a sample
goes to the nearest tick (so it is within half a period of it); a tick that receives no sample
of a sensor has an empty cell (NaN); when a stream has several samples in one tick (it is
faster than 1/Ts, or its stamps jitter), the one nearest to the tick is kept and the others are
counted. The grid's phase t_0 comes from the link encoder of the first joint (the circular mean
of its stamps' offsets from the grid), so that a stream published every tick lands one sample per
tick however its stamps jitter below Ts/2.

The log spans the ticks where q, theta and tau_m have all started and none has ended yet (what
is cut is reported); a tick inside it where one of them has no sample is an empty cell, as for
any sensor, or with ``hold`` repeats the previous tick's value (counted).
Stamps are sorted first (out-of-order stamps are counted); a stamp equal to an earlier one of the
same stream is a duplicate: the first is kept and the others counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sea_multilink.errors import RecordingError
from sea_multilink.ros_import.mapping import Channel
from sea_multilink.ros_import.recording import StreamSamples

__all__ = ["ColumnStats", "Grid", "StreamStats", "grid_phase", "place", "span", "stream_stats"]

_GAP_FACTOR = 1.5  # an interval longer than 1.5 x the stream's median interval is a gap


@dataclass(frozen=True)
class StreamStats:
    """What the stamps of one stream look like.

    Attributes:
        topic, frame_id, stamp, msgtype: the stream.
        messages: samples (messages that passed the frame_id filter).
        rate: 1 / median interval of the sorted distinct stamps [Hz] (0 if fewer than 2).
        out_of_order: stamps earlier than the one before them, in recording order.
        max_back: the largest such step back [s].
        duplicates: stamps equal to an earlier one (the later ones are dropped).
        skipped: messages with another frame_id.
    """

    topic: str
    frame_id: str | None
    stamp: str
    msgtype: str
    messages: int
    rate: float
    out_of_order: int
    max_back: float
    duplicates: int
    skipped: int


@dataclass(frozen=True)
class ColumnStats:
    """How one channel filled its column(s).

    Attributes:
        column, topic: the channel.
        samples: finite samples read. missing: messages without the element (name, index).
        non_finite: NaN or inf values (treated as no sample).
        outside: samples before or after the log's span. extra: samples dropped because the
            tick already had a nearer one.
        ticks: ticks with a sample, of ``n_ticks``.
        gaps: intervals without a sample longer than 1.5 x the median interval, the span's
            start and end included. longest_gap, longest_gap_at: its length and start [s of t].
        held: ticks filled with the previous value (every-tick columns with ``hold``).
        offset_median, offset_max: stamp minus its tick [s] (median, largest magnitude).
    """

    column: str
    topic: str
    samples: int
    missing: int
    non_finite: int
    outside: int
    extra: int
    ticks: int
    n_ticks: int
    gaps: int
    longest_gap: float
    longest_gap_at: float
    held: int
    offset_median: float
    offset_max: float


@dataclass(frozen=True)
class Grid:
    """The ticks t_k = base + phase + k·Ts [ns] for k in [k_start, k_end]; ``base`` is an
    integer stamp, so that differences of int64 stamps stay exact in float64."""

    base_ns: int
    phase_ns: float
    Ts_ns: float
    k_start: int
    k_end: int

    @property
    def n_ticks(self) -> int:
        return self.k_end - self.k_start + 1

    def tick(self, stamps_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest tick index of each stamp and the stamp's offset from it [ns]."""
        rel = (stamps_ns - self.base_ns).astype(np.float64) - self.phase_ns
        k = np.floor(rel / self.Ts_ns + 0.5).astype(np.int64)
        return k, rel - k * self.Ts_ns

    @property
    def start_stamp_ns(self) -> int:
        """The stamp of tick k_start (t = 0 of the log) [ns]."""
        return self.base_ns + round(self.phase_ns + self.k_start * self.Ts_ns)


def stream_stats(s: StreamSamples) -> StreamStats:
    st = s.stamps
    d = np.diff(st)
    back = d[d < 0]
    srt = np.sort(st)
    distinct = np.unique(srt)
    rate = 1e9 / float(np.median(np.diff(distinct))) if distinct.size > 1 else 0.0
    return StreamStats(
        topic=s.topic,
        frame_id=s.frame_id,
        stamp=s.stamp,
        msgtype=s.msgtype,
        messages=int(st.size),
        rate=rate,
        out_of_order=int(back.size),
        max_back=float(-back.min()) * 1e-9 if back.size else 0.0,
        duplicates=int(st.size - distinct.size),
        skipped=s.skipped,
    )


def _first_of_each(stamps: np.ndarray) -> np.ndarray:
    """Indices that sort the stamps (stable), keeping the first of equal stamps."""
    order = np.argsort(stamps, kind="stable")
    keep = np.ones(order.size, dtype=bool)
    keep[1:] = np.diff(stamps[order]) != 0
    return order[keep]


def grid_phase(ref: StreamSamples, column: str, Ts: float) -> tuple[int, float]:
    """(base, phase) [ns]: the first finite sample of ``column`` and the mean offset of all of
    its stamps from the grid through it. The mean is circular (of exp(2πi·offset/Ts)): the
    offsets wrap at ±Ts/2, so a plain mean or median fails when the first stamp itself is
    late or early by a jitter."""
    vals = ref.values[column]
    st = ref.stamps[np.isfinite(vals)]
    if st.size == 0:
        raise RecordingError(
            f"{column}: no finite sample on topic '{ref.topic}'; the link encoder sets the ticks"
        )
    s0 = int(st.min())
    Ts_ns = Ts * 1e9
    angle = 2 * np.pi * np.mod((st - s0).astype(np.float64), Ts_ns) / Ts_ns
    mean = np.angle(np.mean(np.exp(1j * angle)))
    return s0, float(mean / (2 * np.pi) * Ts_ns)


def _valid(vals: np.ndarray) -> np.ndarray:
    return np.isfinite(vals) if vals.ndim == 1 else np.all(np.isfinite(vals), axis=1)


def span(
    streams: dict[tuple[str, str | None, str], StreamSamples],
    channels: list[Channel],
    base_phase: tuple[int, float],
    Ts: float,
) -> tuple[Grid, dict[str, tuple[float, float]]]:
    """The ticks where every q, theta, tau_m channel has started and not yet ended, and each of
    those channels' first and last tick [s from t0] (to report what was cut)."""
    g = Grid(*base_phase, Ts * 1e9, 0, 0)
    ends: dict[str, tuple[int, int]] = {}
    for ch in channels:
        if not ch.every_tick:
            continue
        s = streams[ch.stream]
        ok = _valid(s.values[ch.column])
        if not ok.any():
            what = (
                f"none of its {s.missing[ch.column]} messages has the element "
                + (f"named '{ch.name}'" if ch.name is not None else f"[{ch.element}]")
                + " (`sea-multilink recording-info` lists the names of its first message)"
                if s.missing[ch.column]
                else f"its {len(s.stamps)} values are all NaN or infinite"
            )
            raise RecordingError(
                f"{ch.column}: no finite sample on topic '{ch.topic}' (mapping key "
                f"'{ch.key}'): {what}"
            )
        k, _ = g.tick(s.stamps[ok])
        ends[ch.column] = (int(k.min()), int(k.max()))
    k_start = max(a for a, _ in ends.values())
    k_end = min(b for _, b in ends.values())
    if k_end < k_start:
        raise RecordingError(
            "q, theta and tau_m do not overlap in time: "
            + ", ".join(f"{c} from {a * Ts:.3f} to {b * Ts:.3f} s" for c, (a, b) in ends.items())
            + " from the first link-encoder stamp: stamps from different clocks (a device's "
            "boot time against the wall clock)? Every source's stamp must be on one clock: "
            "choose stamp: header or stamp: log per source so that they are"
        )
    return Grid(*base_phase, Ts * 1e9, k_start, k_end), {
        c: (a * Ts, b * Ts) for c, (a, b) in ends.items()
    }


def place(
    s: StreamSamples, ch: Channel, grid: Grid, *, hold: bool
) -> tuple[np.ndarray, ColumnStats]:
    """The column(s) of ``ch`` on the grid, (N,) or (N, 3), NaN = no sample, and its stats."""
    vals = s.values[ch.column]
    N = grid.n_ticks
    Ts = grid.Ts_ns * 1e-9
    non_finite = int((~_valid(vals)).sum()) - s.missing[ch.column]
    first = _first_of_each(s.stamps)  # sorted, duplicates dropped
    st, v = s.stamps[first], vals[first]
    ok = _valid(v)
    st, v = st[ok], v[ok]
    k, off = grid.tick(st)
    inside = (k >= grid.k_start) & (k <= grid.k_end)
    outside = int((~inside).sum())
    k, off, v = k[inside] - grid.k_start, off[inside], v[inside]
    order = np.lexsort((np.abs(off), k))  # by tick, nearest first
    k, off, v = k[order], off[order], v[order]
    first_in_tick = np.ones(k.size, dtype=bool)
    first_in_tick[1:] = np.diff(k) != 0
    extra = int((~first_in_tick).sum())
    k, off, v = k[first_in_tick], off[first_in_tick], v[first_in_tick]
    out = np.full((N, *v.shape[1:]), np.nan)
    out[k] = v
    held = 0
    if hold and ch.every_tick and k.size:
        empty = np.isnan(out)
        held = int(empty.sum())
        idx = np.where(~empty, np.arange(N), 0)
        np.maximum.accumulate(idx, out=idx)
        out = out[idx]
    gaps, longest, at = 0, 0.0, 0.0
    if k.size:
        edges = np.concatenate(([-1], k, [N]))  # the span's ends count
        d = np.diff(edges)
        nominal = max(1.0, float(np.median(np.diff(k)))) if k.size > 1 else 1.0
        is_gap = d > _GAP_FACTOR * nominal
        gaps = int(is_gap.sum())
        if gaps:
            i = int(np.argmax(np.where(is_gap, d, 0)))
            longest = float(d[i] - 1) * Ts
            at = float(edges[i] + 1) * Ts
    stats = ColumnStats(
        column=ch.column,
        topic=ch.topic,
        samples=int(ok.sum()),
        missing=s.missing[ch.column],
        non_finite=non_finite,
        outside=outside,
        extra=extra,
        ticks=int(k.size),
        n_ticks=N,
        gaps=gaps,
        longest_gap=longest,
        longest_gap_at=at,
        held=held,
        offset_median=float(np.median(off)) * 1e-9 if off.size else 0.0,
        offset_max=float(off[np.argmax(np.abs(off))]) * 1e-9 if off.size else 0.0,
    )
    return out, stats
