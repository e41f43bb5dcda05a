"""A ROS 2 recording (rosbag2 or MCAP) to a log: read the mapped channels, put them on the Ts
grid (an empty cell where a column has no sample in a tick, q, theta and tau_m included, or
the previous value with ``hold``), and say what was found (docs/import.md)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sea_multilink.errors import RecordingError
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot
from sea_multilink.ros_import.grid import (
    ColumnStats,
    Grid,
    StreamStats,
    grid_phase,
    place,
    span,
    stream_stats,
)
from sea_multilink.ros_import.mapping import (
    Channel,
    ImportMapping,
    load_mapping,
    resolve_channels,
)
from sea_multilink.ros_import.recording import StreamSamples, read_channels

__all__ = ["ImportReport", "ImportResult", "import_recording"]


@dataclass(frozen=True)
class ImportReport:
    """What an import found.

    Attributes:
        recording: path, form and topics (type, message count) of the recording.
        Ts: the robot's control period [s]. n_ticks: ticks of the log.
        t0_stamp_ns: the stamp of the log's t = 0 [ns, the recording's clock].
        every_tick_span: per q/theta/tau_m column, its first and last tick [s from t = 0 of
            the grid before trimming] (the log keeps the overlap).
        cut_start, cut_end: time cut at the start and the end because one of q, theta, tau_m
            had not started or had already ended [s].
        streams: one per stream (topic, frame_id, stamp source). columns: one per channel.
    """

    recording: dict[str, Any]
    Ts: float
    n_ticks: int
    t0_stamp_ns: int
    every_tick_span: dict[str, tuple[float, float]]
    cut_start: float
    cut_end: float
    streams: tuple[StreamStats, ...]
    columns: tuple[ColumnStats, ...]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (for the log's metadata sidecar)."""
        d = asdict(self)
        d["every_tick_span"] = {k: list(v) for k, v in self.every_tick_span.items()}
        return d

    def format(self) -> str:
        """The summary the ``import`` command prints."""
        rec = self.recording
        lines = [
            f"{rec['path']} ({rec['form']}): {len(rec['topics'])} topics; log of "
            f"{self.n_ticks} ticks of Ts = {self.Ts:g} s ({self.n_ticks * self.Ts:.3f} s), "
            f"t = 0 at stamp {self.t0_stamp_ns // 10**9}.{self.t0_stamp_ns % 10**9:09d} s",
        ]
        if self.cut_start or self.cut_end:
            lines.append(
                f"cut {self.cut_start:.3f} s at the start and {self.cut_end:.3f} s at the end, "
                "where one of q, theta, tau_m had no samples yet or any more: "
                + ", ".join(f"{c} {a:.3f}..{b:.3f} s" for c, (a, b) in self.every_tick_span.items())
            )
        lines.append(
            f"{'topic':<24} {'stamp':<6} {'msgs':>7} {'rate [Hz]':>9} {'out of order':>12} "
            f"{'duplicates':>10}  type"
        )
        for s in self.streams:
            name = s.topic + (f" [{s.frame_id}]" if s.frame_id else "")
            back = f" (up to {s.max_back * 1e3:.3g} ms back)" if s.out_of_order else ""
            skip = f", {s.skipped} other frame_id" if s.skipped else ""
            lines.append(
                f"{name:<24} {s.stamp:<6} {s.messages:>7} {s.rate:>9.1f} {s.out_of_order:>12} "
                f"{s.duplicates:>10}  {s.msgtype}{back}{skip}"
            )
        lines.append(
            f"{'column':<22} {'ticks with a sample':>20} {'extra':>6} {'outside':>7} "
            f"{'gaps':>5} {'longest gap':>22} {'held':>5} {'stamp - tick [ms]':>18}"
        )
        for c in self.columns:
            pct = 100.0 * c.ticks / c.n_ticks if c.n_ticks else 0.0
            gap = f"{c.longest_gap:.3f} s at {c.longest_gap_at:.3f}" if c.gaps else "-"
            lines.append(
                f"{c.column:<22} {c.ticks:>11} ({pct:5.1f} %) {c.extra:>6} {c.outside:>7} "
                f"{c.gaps:>5} {gap:>22} {c.held:>5} "
                f"{c.offset_median * 1e3:>8.3f} / {c.offset_max * 1e3:.3f}"
            )
            notes = []
            if (
                c.column.split(".", 1)[0] in ("q", "theta", "tau_m")
                and c.ticks + c.held < c.n_ticks
            ):
                notes.append(
                    f"no sample in {c.n_ticks - c.ticks - c.held} of {c.n_ticks} ticks: empty "
                    "cells, which the estimators predict through (--hold repeats the previous "
                    "value instead)"
                )
            if c.missing:
                notes.append(f"{c.missing} messages without its element")
            if c.non_finite:
                notes.append(f"{c.non_finite} non-finite values (left empty)")
            if notes:
                lines.append(f"  {c.column}: " + "; ".join(notes))
        return "\n".join(lines)


@dataclass(frozen=True)
class ImportResult:
    """The imported log and what the import found."""

    log: SeaLog
    report: ImportReport

    def meta(self, **extra: Any) -> dict[str, Any]:
        """The log's metadata sidecar: the report plus ``extra`` (paths of the inputs)."""
        return {**extra, "import": self.report.as_dict()}


def import_recording(
    path: str | Path,
    robot: SeaRobot,
    mapping: ImportMapping | str | Path,
    *,
    hold: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> ImportResult:
    """Import a ROS 2 recording as a log of ``robot`` (docs/import.md).

    Args:
        path: a rosbag2 directory (sqlite3 or mcap storage), a ``.mcap`` or a ``.db3`` file.
        robot: gives Ts, the joints and accelerometers, the gear ratios.
        mapping: an :class:`ImportMapping` or the path of its YAML file.
        hold: a tick where q, theta or tau_m has no sample repeats the previous tick's value
            (counted as ``held``) instead of leaving its cell empty (the default: "no sample",
            counted in the report's ``ticks with a sample``, docs/log-format.md).
        progress: called with (messages read, total).

    Raises:
        MappingError: the mapping is invalid or does not fit the robot or the recording.
        RecordingError: unreadable recording, a mapped topic missing, no overlap of q, theta
            and tau_m; a mapped column without a single sample in the log's span.
        MissingDependencyError: rosbags is not installed.
    """
    m = mapping if isinstance(mapping, ImportMapping) else load_mapping(mapping)
    channels = resolve_channels(m, robot)
    streams, info = read_channels(path, channels, mapping_file=m.path, progress=progress)
    Ts = float(robot.config.Ts)
    ref = next(ch for ch in channels if ch.kind == "q")
    t0 = grid_phase(streams[ref.stream], ref.column, Ts)
    grid, ends = span(streams, channels, t0, Ts)
    N = grid.n_ticks
    arrays: dict[str, np.ndarray] = {}
    stats: list[ColumnStats] = []
    for ch in channels:
        arrays[ch.column], st = place(streams[ch.stream], ch, grid, hold=hold)
        stats.append(st)
    empty = [
        _why_empty(ch, st, streams[ch.stream], grid, m.path)
        for ch, st in zip(channels, stats, strict=True)
        if st.ticks == 0
    ]
    if empty:
        raise RecordingError(
            "no sample in the log's span for " + "; ".join(empty)
            + "; check the topic, frame_id and stamp in the mapping"
        )  # fmt: skip
    J, S = robot.n, len(robot.sensor_names)
    q, theta, tau_m = (np.empty((N, J)) for _ in range(3))
    acc = np.full((N, S, 3), np.nan)
    gyro = np.full((N, S, 3), np.nan)
    has_gyro = False
    ref_arr = np.full((N, J), np.nan)
    has_ref = False
    for ch in channels:
        a = arrays[ch.column]
        if ch.kind == "acc":
            acc[:, ch.index] = a
        elif ch.kind == "gyro":
            gyro[:, ch.index] = a
            has_gyro = True
        elif ch.kind == "tau_ext_ref":
            ref_arr[:, ch.index] = a
            has_ref = True
        else:
            {"q": q, "theta": theta, "tau_m": tau_m}[ch.kind][:, ch.index] = a
    log = SeaLog(
        t=np.arange(N, dtype=np.float64) * Ts,
        joint_names=robot.joint_names,
        sensor_names=robot.sensor_names,
        q=q,
        theta=theta,
        tau_m=tau_m,
        acc=acc,
        tau_ext_ref=ref_arr if has_ref else None,
        gyro=gyro if has_gyro else None,
    )
    k0 = min(a for a, _ in ends.values())
    k1 = max(b for _, b in ends.values())
    report = ImportReport(
        recording=info,
        Ts=Ts,
        n_ticks=N,
        t0_stamp_ns=grid.start_stamp_ns,
        every_tick_span={c: (a - grid.k_start * Ts, b - grid.k_start * Ts)
                         for c, (a, b) in ends.items()},
        cut_start=(grid.k_start * Ts - k0),
        cut_end=(k1 - grid.k_end * Ts),
        streams=tuple(stream_stats(s) for s in streams.values()),
        columns=tuple(stats),
    )  # fmt: skip
    return ImportResult(log, report)


def _stamp_s(ns: int) -> str:
    return f"{ns // 10**9}.{ns % 10**9:09d}"


def _why_empty(
    ch: Channel, st: ColumnStats, s: StreamSamples, grid: Grid, mapping_file: Path | None
) -> str:
    """Why a mapped sensor has no sample in the log's span, with the values that show it: the
    frame_ids the topic does carry, or its stamps' range against the log's (another clock)."""
    what = f"{ch.column} (topic '{ch.topic}', {st.samples} samples in all"
    where = (
        f"mapping key '{ch.key}.%s' in {mapping_file}"
        if mapping_file
        else f"mapping key '{ch.key}.%s'"
    )
    if st.samples == 0 and ch.frame_id is not None and s.other_frame_ids:
        seen = ", ".join(f"'{f}' ({n} messages)" for f, n in sorted(s.other_frame_ids.items()))
        return (
            f"{what}): frame_id '{ch.frame_id}' ({where % 'frame_id'}) is on none of its "
            f"messages; the frame_ids on the topic: {seen}"
        )
    if st.samples and st.outside == st.samples:
        end_ns = grid.start_stamp_ns + round((grid.n_ticks - 1) * grid.Ts_ns)
        return (
            f"{what}): every stamp (stamp: {ch.stamp}, {where % 'stamp'}) lies outside the "
            f"log's span: they run from {_stamp_s(int(s.stamps.min()))} to "
            f"{_stamp_s(int(s.stamps.max()))} s, the log from {_stamp_s(grid.start_stamp_ns)} to "
            f"{_stamp_s(end_ns)} s; a sensor whose header stamps use another clock than the "
            "encoders' (its boot time, not the wall clock) needs stamp: log or a synchronised clock"
        )
    return f"{what})"
