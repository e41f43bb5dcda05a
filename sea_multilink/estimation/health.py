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
NIS exceeds ``limit`` (more than half of its values do: for an even count both middle values)
is inconsistent, and consecutive such blocks form a stretch. The median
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

The NIS of a joint names a link, not the sensor: a fault on one link pulls the others' NIS up
too, and not always the most: with arm3's shoulder sensor dead, the arm filter's largest NIS is
the shoulder's (1.3e5), but the bank's is the elbow's (9.2e5 against 1.2e5: its measured offsets
carry the shoulder's readings to the elbow's filter). So :func:`isolate_fault` estimates a
stretch of the log again without each accelerometer in turn: the one whose removal brings every
joint back under the limit is the faulty one (``estimate`` prints it; ``--drop-sensor NAME``
runs the whole log without it).

Online (:class:`OnlineHealth`, the rig runner's monitor, ``rig run --on-sensor-fault``): the
same rule on the same window, sliding: a joint goes bad at the tick at which more than half
of its last ``window_s`` of NIS values exceed the limit. A block the offline rule marks bad is
such a window, so the online monitor trips on every stretch :func:`inconsistent_stretches`
finds, by the end of its first block at the latest (tested); it trips ``window_s``/2 after
a fault begins (once a whole window has been seen), and also on a fault of half a window or
more that straddles two blocks, which the offline rule may split below the limit. Per tick it
costs about one RNEA, 4 µs, mostly the call into its compiled kernel
(benchmarks/bench_estimator.py).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np
from numba import njit
from numpy.typing import NDArray

import sea_multilink.compiled  # noqa: F401  (numba's cache directory, before any @njit)
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

#: A 1 s median of a joint's NIS above this is a fault (module docstring).
NIS_FAULT_LIMIT = 1000.0
#: Block length [s] of the medians.
HEALTH_WINDOW_S = 1.0


#: A joint whose NIS median over the whole log is below this has a filter far less certain
#: than its errors: a consistent filter's median is at least 0.45 (χ² with one degree of
#: freedom), and the bundled robots' filters read 2-4.
NIS_QUIET_MEDIAN = 0.05


def quiet_joints(
    nis: FloatArray, joint_names: tuple[str, ...], floor: float = NIS_QUIET_MEDIAN
) -> list[tuple[str, float]]:
    """(name, median) of the joints whose NIS median over the log is below ``floor``: the
    filter's predicted innovation covariance is far above what its measurements show, i.e.
    its process noise is far too large for the joint (a user's SO-101 with the arm-dynamics
    filter: medians 0.0015-0.0046 on its light wrist joints, whose q̇ error was 58 x the
    motion), and its estimates are as noisy as that noise lets them be."""
    nis = np.asarray(nis, float).reshape(-1, len(joint_names))
    if not len(nis):
        return []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a joint without any update: NaN
        med = np.nanmedian(np.where(nis > 0, nis, np.nan), axis=0)  # 0: no measurement used
    return [(n, float(m)) for n, m in zip(joint_names, med, strict=True) if m < floor]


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


def block_medians(
    t: FloatArray, nis: FloatArray, window_s: float = HEALTH_WINDOW_S
) -> tuple[FloatArray, int]:
    """Each joint's median NIS over consecutive blocks of ``window_s`` [s]: (n_blocks, n),
    and the block length in ticks. Whole blocks, and a last one of at least half a block: a
    shorter stretch (a log of less than half a block: no block) is too short to tell a fault
    from a transient."""
    t = np.asarray(t, float)
    nis = np.asarray(nis, float).reshape(len(t), -1)
    N = len(t)
    if N < 2:
        return np.zeros((0, nis.shape[1])), 1
    w = max(1, round(window_s / float(np.median(np.diff(t)))))
    n_blocks = N // w + (1 if N % w >= w / 2 else 0)
    meds = [np.nanmedian(nis[b * w : (b + 1) * w], axis=0) for b in range(n_blocks)]
    return np.array(meds).reshape(n_blocks, nis.shape[1]), w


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
    meds, w = block_medians(t, nis, window_s)
    above = np.zeros(meds.shape)  # per block: its finite NIS values over the limit, minus half
    for b in range(len(meds)):  # of its finite values (> 0: the median exceeds the limit)
        block = nis[b * w : (b + 1) * w]
        with np.errstate(invalid="ignore"):
            above[b] = (block > limit).sum(axis=0) - 0.5 * np.isfinite(block).sum(axis=0)
    out: list[Stretch] = []
    for j, name in enumerate(joint_names):
        med = meds[:, j]
        # more than half of the block over the limit: its median over it (both middle values
        # for an even count), the rule OnlineHealth applies to a sliding window
        bad = above[:, j] > 0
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


#: Length [s] of the stretch :func:`isolate_fault` estimates again per sensor left out.
ISOLATION_S = 5.0


def without_sensors(log: SeaLog, names: list[str] | tuple[str, ...]) -> SeaLog:
    """The log with the readings (accelerometer and gyro) of the sensors ``names`` removed
    (NaN: the filters take them as missing).

    Raises:
        InputError: a name that is not one of the log's accelerometers.
    """
    acc, gyro = log.acc.copy(), None if log.gyro is None else log.gyro.copy()
    for name in names:
        if name not in log.sensor_names:
            raise InputError(
                f"no accelerometer '{name}' in the log; its accelerometers are "
                f"{list(log.sensor_names)}"
            )
        k = log.sensor_names.index(name)
        acc[:, k] = np.nan
        if gyro is not None:
            gyro[:, k] = np.nan
    return replace(log, acc=acc, gyro=gyro)


def isolate_fault(
    robot: SeaRobot,
    log: SeaLog,
    settings: EstimatorSettings,
    stretch: Stretch,
    *,
    seconds: float = ISOLATION_S,
) -> dict[str, float]:
    """For each accelerometer, the largest block median NIS over every joint when ``seconds``
    of the log from the start of ``stretch`` are estimated again without that sensor's
    readings (module docstring): a value at or below the fault limit clears it."""
    i0 = int(np.searchsorted(log.t, stretch.t0))
    n = max(round(seconds / log.Ts), round(HEALTH_WINDOW_S / log.Ts))
    part = log.ticks(i0, min(log.n_ticks, i0 + n))
    out = {}
    for name in log.sensor_names:
        est = estimate_log(robot, without_sensors(part, [name]), settings)
        meds, _ = block_medians(est.t, est["nis"])
        out[name] = float(np.nanmax(meds))
    return out


class OnlineHealth:
    """The sliding-window NIS monitor (module docstring): :meth:`update` once per tick with
    the estimator's NIS per joint; :attr:`bad` tells which joints' window median is over the
    limit now, :attr:`newly` which went bad at this tick (each once per stretch: again only
    after its window has cleared), and ``update`` returns whether any did."""

    def __init__(
        self,
        joint_names: tuple[str, ...],
        Ts: float,
        *,
        window_s: float = HEALTH_WINDOW_S,
        limit: float = NIS_FAULT_LIMIT,
    ):
        n = len(joint_names)
        self.joint_names = joint_names
        self.limit = float(limit)
        self.window = max(1, round(window_s / Ts))  # [ticks], as block_medians counts them
        self._above = np.zeros((self.window, n), dtype=np.bool_)  # ring of "NIS > limit"
        self._finite = np.zeros((self.window, n), dtype=np.bool_)
        self._counts = np.zeros((2, n), dtype=np.int64)  # above, finite over the ring
        self._pos = np.zeros(2, dtype=np.int64)  # next slot, ticks seen
        self.bad = np.zeros(n, dtype=np.bool_)
        self.newly = np.zeros(n, dtype=np.bool_)

    def update(self, nis: FloatArray) -> bool:
        """Take this tick's NIS (n,); True when a joint has just gone bad (:attr:`newly`)."""
        return bool(
            _health_tick(
                nis,
                self.limit,
                self._above,
                self._finite,
                self._counts,
                self._pos,
                self.bad,
                self.newly,
            )
        )

    def share_above(self, joint: int) -> float:
        """The fraction of joint ``joint``'s finite NIS values in the window over the limit."""
        return float(self._counts[0, joint] / max(self._counts[1, joint], 1))


@njit(cache=True)
def _health_tick(nis, limit, above, finite, counts, pos, bad, newly):  # type: ignore[no-untyped-def]
    """One tick of :class:`OnlineHealth`: the ring's oldest entry replaced by this tick's,
    the counts kept; a joint is bad when the window is full and more than half of its finite
    values exceed ``limit``; newly: bad now and not at the tick before. Returns whether any
    joint is newly bad."""
    w = above.shape[0]
    k = pos[0]
    tripped = False
    for j in range(len(nis)):
        counts[0, j] -= above[k, j]
        counts[1, j] -= finite[k, j]
        f = np.isfinite(nis[j])
        a = f and nis[j] > limit
        above[k, j], finite[k, j] = a, f
        counts[0, j] += a
        counts[1, j] += f
        now = pos[1] + 1 >= w and 2 * counts[0, j] > counts[1, j]
        newly[j] = now and not bad[j]
        tripped = tripped or newly[j]
        bad[j] = now
    pos[0] = (k + 1) % w
    pos[1] += 1
    return tripped
