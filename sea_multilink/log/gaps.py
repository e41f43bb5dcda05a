"""Missing samples of the columns sampled every tick: q.*, theta.* and tau_m.*.

A cell of these columns is empty when the encoder had no sample in that tick (a bus error, a
skipped frame) or the whole tick's measurement never arrived (a datagram lost on the wire: the
rig runner writes the tick with the command it sent and empty measurement cells; a spacing of
k ticks in an older or third-party log is read as k - 1 rows with every cell empty). Nothing
is made up for them: the estimators predict through them (docs/log-format.md, "Empty cells").
This module counts them and finds the longest stretch of each column, for ``log-info``,
``estimate`` and the refusal of a log with too long a stretch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sea_multilink.log.model import SeaLog
from sea_multilink.log.schema import JOINT_GROUPS

__all__ = ["DEFAULT_MAX_GAP_S", "GapReport", "Stretch", "empty_runs", "gap_report"]

#: A stretch of a q.* or theta.* column without a sample longer than this [s] makes a run
#: "not a result" in ``estimate`` (``--max-gap``): docs/log-format.md, "Empty cells".
DEFAULT_MAX_GAP_S = 0.1


def empty_runs(missing: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """The runs of True in a (N,) mask, as (start, stop) tick ranges (stop exclusive)."""
    m = np.concatenate([[False], np.asarray(missing, bool), [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


@dataclass(frozen=True)
class Stretch:
    """Ticks start..stop-1 of ``column`` without a sample (tick = row of the log in memory,
    0-based: the file's line minus 2 unless ticks were reinserted where t skipped some)."""

    column: str
    start: int
    stop: int
    t0: float  # time of the first tick without a sample [s]
    t_last: float  # time of the last one [s]
    Ts: float  # [s]

    @property
    def ticks(self) -> int:
        return self.stop - self.start

    @property
    def seconds(self) -> float:
        """How long the column had no sample: ticks × Ts [s]."""
        return self.ticks * self.Ts

    def describe(self) -> str:
        return (
            f"{self.column}: no sample for {self.ticks} tick(s) ({self.seconds:.4g} s), "
            f"t = {self.t0:.4f}..{self.t_last:.4f} s (ticks {self.start}-{self.stop - 1})"
        )


@dataclass(frozen=True)
class GapReport:
    """The empty cells of a log's every-tick columns.

    Attributes:
        n_ticks: rows of the log.
        lost: ticks without any measurement (every q.*, theta.*, acc.* and gyro.* cell
            empty: a tick lost on the wire, or reinserted where t skipped whole ticks; the
            command tau_m.* may be there).
        longest_lost: the longest run of such ticks (None if there is none).
        missing: empty cells per column of q.*, theta.*, tau_m.* (columns with any).
        longest: the longest stretch per column of ``missing``.
    """

    n_ticks: int
    lost: int
    longest_lost: Stretch | None
    missing: dict[str, int] = field(default_factory=dict)
    longest: dict[str, Stretch] = field(default_factory=dict)

    def lines(self) -> list[str]:
        """What ``log-info`` and ``estimate`` print: the lost ticks, then each column."""
        out = []
        if self.lost:
            assert self.longest_lost is not None
            s = self.longest_lost
            out.append(
                f"ticks lost (no measurement at all): {self.lost} of {self.n_ticks}, longest "
                f"gap {s.ticks} tick(s) ({s.seconds:.4g} s) from t = {s.t0:.4f} s (tick "
                f"{s.start})"
            )
        for col, count in self.missing.items():
            s = self.longest[col]
            out.append(
                f"empty {col}: {count} of {self.n_ticks} ticks "
                f"({100 * count / self.n_ticks:.3g} %), longest {s.ticks} tick(s) "
                f"({s.seconds:.4g} s) from t = {s.t0:.4f} s (tick {s.start})"
            )
        return out

    def too_long(self, max_s: float, groups: tuple[str, ...] = ("q", "theta")) -> list[Stretch]:
        """The longest stretch of each column of ``groups`` that lasts more than max_s [s]
        (by half a tick or more: 50 ticks of 2 ms are not longer than 0.1 s)."""
        return [
            s
            for c, s in self.longest.items()
            if c.split(".", 1)[0] in groups and s.seconds > max_s + 0.5 * s.Ts
        ]


def gap_report(log: SeaLog) -> GapReport:
    """Count the empty cells of q.*, theta.*, tau_m.* and the ticks without a measurement
    (no q.*, theta.*, acc.* or gyro.* sample)."""
    N = log.n_ticks
    Ts = log.Ts if N > 1 else float("nan")

    def longest(column: str, missing: NDArray[np.bool_]) -> Stretch:
        a, b = max(empty_runs(missing), key=lambda r: r[1] - r[0])
        return Stretch(column, a, b, float(log.t[a]), float(log.t[b - 1]), Ts)

    missing: dict[str, int] = {}
    runs: dict[str, Stretch] = {}
    for group in JOINT_GROUPS:
        x = getattr(log, group)
        for j, joint in enumerate(log.joint_names):
            empty = np.isnan(x[:, j])
            if empty.any():
                col = f"{group}.{joint}"
                missing[col] = int(empty.sum())
                runs[col] = longest(col, empty)
    no_meas = np.asarray(np.isnan(log.q).all(axis=1) & np.isnan(log.theta).all(axis=1))
    no_meas &= np.isnan(log.acc).all(axis=(1, 2))
    if log.gyro is not None:
        no_meas &= np.isnan(log.gyro).all(axis=(1, 2))
    lost = int(no_meas.sum())
    return GapReport(N, lost, longest("ticks", no_meas) if lost else None, missing, runs)
