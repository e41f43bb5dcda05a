"""Sensor health from the filter's own consistency: stretches where a joint's NIS is far beyond
anything a working sensor produces.

A sensor that reads something other than what the config says it is (a dead or disconnected
part that outputs noise around zero, a sensor on another link, readings in g instead of m/s²,
swapped axes) is not *impossible* sample by sample (:mod:`sea_multilink.inputs.gating` lets
it through), but every filter that fuses it is pulled away from the truth: on arm3, the
shoulder's accelerometer reading only its noise made DE's RMS error 4.4 / 15.9 / 3.0 N·m
against 0.02 / 0.03 / 0.01 N·m, with nothing said. Its innovations say it: the normalised
innovation squared (NIS, ``nis.<joint>``: the joint's encoder and its link's sensors) then
has medians of 1e4-1e5 over every second, where a consistent filter's is its degrees of
freedom (χ² median 2.4 for 3, 3.4 for 4).

The rule: the log is cut into blocks of ``window_s`` (1 s); a block in which a joint's median
NIS exceeds ``limit`` is inconsistent, and consecutive such blocks form a stretch. The median
ignores the short bursts of contact onsets and impacts. The default limit, 1000, sits between
what the bundled robots produce and what a fault does, by about 30x on either side, measured
with ``python benchmarks/sensor_health.py healthy`` and ``... faults`` (docs/estimation.md
"Sensor health"): on the seven-stage and excitation runs of paper_rig, arm3, tilt3, the
Panda, the UR5 and the Z1, the largest 1 s median of working sensors is 33.7 with the
per-joint bank (tilt3's elbow, whose filter does not see the base's motion) and 9.7 with the
arm filter; a dead sensor, one read in g, one with x and y swapped and one on the wrong link
(arm3, the Panda) give 3.8e4 to 9.0e5. A sensor merely worse than its spec stays far below
(noise 2x: 8.8 on arm3): this finds faults, not a poor calibration (that is the calibration's
fit-quality guard).

The NIS of a joint names the link, not the sensor: with the arm filter (or the bank's measured
offsets, which carry each link's readings to the next) a fault on one link pulls the others'
NIS up too; :func:`inconsistent_stretches` reports every joint, the caller names the sensors on
the worst one's link, and ``estimate --drop-sensor NAME`` runs the log without one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: A 1 s median of a joint's NIS above this is a fault (module docstring).
NIS_FAULT_LIMIT = 1000.0
#: Block length [s] of the medians.
HEALTH_WINDOW_S = 1.0


@dataclass(frozen=True)
class Stretch:
    """Consecutive blocks in which a joint's median NIS exceeds the limit: the joint's index
    and name, the first block's start and the last block's end [s], and the largest block
    median (peak) and the median of the whole stretch."""

    joint: int
    name: str
    t0: float
    t1: float
    peak: float
    median: float


def inconsistent_stretches(
    t: FloatArray,
    nis: FloatArray,
    joint_names: tuple[str, ...],
    *,
    window_s: float = HEALTH_WINDOW_S,
    limit: float = NIS_FAULT_LIMIT,
) -> list[Stretch]:
    """The stretches of the log at which a joint's NIS says a sensor is faulty.

    Args:
        t: tick times [s], (N,). nis: the filter's NIS per joint, (N, n) (``nis.<joint>``).
        joint_names: (n,). window_s: block length [s] (the last, shorter block counts if it
            holds at least half a block; a log shorter than that is not checked). limit:
            block median above which a block is inconsistent.

    Returns:
        The stretches, ordered by joint then time (empty: every block consistent).
    """
    t = np.asarray(t, float)
    nis = np.asarray(nis, float).reshape(len(t), -1)
    N = len(t)
    if N < 2:
        return []
    Ts = float(np.median(np.diff(t)))
    w = max(1, round(window_s / Ts))
    # whole blocks, and a last one of at least half a block: a shorter stretch (a log of
    # less than half a block) is too short to tell a fault from a transient
    n_blocks = N // w + (1 if N % w >= w / 2 else 0)
    out: list[Stretch] = []
    for j, name in enumerate(joint_names):
        med = np.array([np.nanmedian(nis[b * w : (b + 1) * w, j]) for b in range(n_blocks)])
        bad = np.nan_to_num(med, nan=0.0) > limit
        d = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
        for a_, b_ in zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0], strict=True):
            a, b = int(a_), int(b_)
            end = min(N, b * w)
            seg = nis[a * w : end, j]
            out.append(
                Stretch(
                    joint=j,
                    name=name,
                    t0=float(t[a * w]),
                    t1=float(t[end - 1]),
                    peak=float(np.max(med[a:b])),
                    median=float(np.nanmedian(seg)),
                )
            )
    return out
