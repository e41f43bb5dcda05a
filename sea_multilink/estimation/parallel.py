"""A long log estimated in windows on several cores (``estimate --jobs``).

The estimator's pass over a log is sequential, but what it gives at a tick depends on the
log only a few time constants around that tick: the filters forget their initial state
(they are exponentially stable), the observers' and differentiation's low-passes decay, and
the smoother's backward pass forgets the end of the log the same way. So an hour-long log is
cut into windows of ``window`` seconds; each window is run by :func:`.estimator.run_estimator`
(the online estimator, and the smoother with ``smooth``) on its own ticks plus ``overlap``
seconds of the log on either side, which it runs over and then drops; the windows' own ticks
are stitched back in order and the offline fields are computed on the whole log
(:func:`.estimator.estimates_of_run`), as :func:`.estimator.estimate_log` does.

The result is not bit for bit the serial pass's: at each cut it differs by what the
estimator still remembers of the ticks before the overlap. tests/test_parallel_estimate.py
measures that difference against the serial pass (mid-motion cuts, a dropout, a gated
stretch); docs/estimation.md gives the figures and what ``overlap`` it takes. Counters
(non-finite, saturated and gated inputs, restarts) count each window's own ticks, so they
add up to the serial pass's when no restart falls in an overlap.

Windows run in worker processes through Dask's local process scheduler (``dask.compute``
with ``scheduler="processes"``): the estimator is Python and Pinocchio calls around numba
kernels, which holds the GIL, so threads would not run in parallel.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Callable

import dask
from dask.callbacks import Callback

from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import (
    EstimateSeries,
    EstimatorRun,
    EstimatorSettings,
    OnlineEstimator,
    check_log,
    estimates_of_run,
    run_estimator,
)
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot

#: Seconds of log a window holds; the least warm-up [s] it runs on either side.
DEFAULT_WINDOW_S = 300.0
MIN_OVERLAP_S = 2.0
#: Warm-up in time constants of the slowest observer low-pass: e^-20 ≈ 2e-9 of it is left.
OVERLAP_TIME_CONSTANTS = 20.0


def default_overlap(settings: EstimatorSettings) -> float:
    """The warm-up [s] of each window: 2 s (measured: the filters' and the smoother's
    difference from the serial pass is at rounding level, 1e-11 N·m on DE, from 1 s on;
    docs/estimation.md), or 20 time constants of the slowest observer low-pass (MOB gain,
    RTOB cutoff) if that is longer."""
    slowest = float(min(settings.mob_gain.min(), settings.rtob_cutoff.min()))
    return max(MIN_OVERLAP_S, OVERLAP_TIME_CONSTANTS / slowest)


def available_cores() -> int:
    """The cores this process may run on (its affinity where the OS reports it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def windows(
    n_ticks: int, Ts: float, window: float, overlap: float
) -> list[tuple[int, int, int, int]]:
    """The windows of a log of ``n_ticks`` at period Ts [s]: (run start, own start, own stop,
    run stop) tick indices, the own ticks consecutive and covering the log, each run range
    the own one widened by ``overlap`` [s] on either side (clipped to the log)."""
    if not (math.isfinite(window) and window > 0):
        raise InputError(f"window must be a positive number of seconds, got {window}")
    if not (math.isfinite(overlap) and overlap >= 0):
        raise InputError(f"overlap must be a non-negative number of seconds, got {overlap}")
    size = max(1, round(window / Ts))
    pad = round(overlap / Ts)
    count = max(1, math.ceil(n_ticks / size))
    edges = [round(i * n_ticks / count) for i in range(count + 1)]  # equal windows
    return [(max(0, a - pad), a, b, min(n_ticks, b + pad)) for a, b in itertools.pairwise(edges)]


def _run_window(
    robot: SeaRobot,
    log: SeaLog,
    settings: EstimatorSettings | None,
    smooth: bool,
    own: tuple[int, int],
    signals: bool,
) -> EstimatorRun:
    """One window: the estimator over its run range (``log``), its own ticks kept."""
    run = run_estimator(robot, log, settings, smooth=smooth, counted=own, signals=signals)
    return run.rows(*own)


def estimate_log_parallel(
    robot: SeaRobot,
    log: SeaLog,
    settings: EstimatorSettings | None = None,
    *,
    smooth: bool = False,
    jobs: int | None = None,
    window: float = DEFAULT_WINDOW_S,
    overlap: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    signals: bool = False,
) -> EstimateSeries:
    """:func:`.estimator.estimate_log` of a long log, in windows of ``window`` [s] with
    ``overlap`` [s] of warm-up on either side (default :func:`default_overlap`), on
    ``jobs`` worker processes (default: every core this process may use). The result
    depends on the windows only, not on ``jobs`` (jobs = 1 runs the same windows one after
    the other in this process). ``progress(ticks done, ticks)`` is called as windows
    finish. ``signals``: as for :func:`.estimator.estimate_log`."""
    check_log(robot, log)
    settings = EstimatorSettings.from_config(robot) if settings is None else settings
    overlap = default_overlap(settings) if overlap is None else overlap
    OnlineEstimator(robot, settings, record=smooth)  # bad settings refused here, not in a worker
    jobs = available_cores() if jobs is None else int(jobs)
    if jobs < 1:
        raise InputError(f"jobs must be at least 1, got {jobs}")
    N = log.n_ticks
    plan = windows(N, log.Ts, window, overlap)
    if jobs == 1 or len(plan) == 1:  # the same windows, here
        tasks = [_run_window(robot, log.ticks(r0, r1), settings, smooth, (a - r0, b - r0), signals)
                 for r0, a, b, r1 in plan]  # fmt: skip
        return estimates_of_run(robot, log, EstimatorRun.concatenate(tasks))
    delayed = dask.delayed(_run_window, pure=False)
    tasks = [
        delayed(robot, log.ticks(r0, r1), settings, smooth, (a - r0, b - r0), signals)
        for r0, a, b, r1 in plan
    ]
    done = [0]

    def posttask(key: object, result: object, dsk: object, state: object, worker: object) -> None:
        if progress is not None and isinstance(result, EstimatorRun):
            done[0] += len(result.q_gated)
            progress(done[0], N)

    with Callback(posttask=posttask):
        parts = dask.compute(*tasks, scheduler="processes", num_workers=min(jobs, len(plan)))
    return estimates_of_run(robot, log, EstimatorRun.concatenate(list(parts)))
