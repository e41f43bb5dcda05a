"""The loop's clock: absolute deadlines, per-tick timing, and the OS's real-time knobs.

Deadlines are absolute, t_k = t_0 + k·Ts on ``time.perf_counter_ns`` (CLOCK_MONOTONIC on
Linux): the loop sleeps until t_k, not for Ts, so a late tick does not shift the ones after
it (``sleep(Ts)`` would drift by every tick's compute time and wake-up latency). Python has
no absolute ``clock_nanosleep``; ``time.sleep`` of the remaining time (itself a
clock_nanosleep on Linux) followed by an optional short busy-wait does the same job.
"""

from __future__ import annotations

import os
import time

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Columns of the timing side file (``<log stem>.timing.csv``), per tick: the tick index, the
#: device time t [s], how late the loop woke after its deadline, the period since the previous
#: wake-up, the wait for the measurement, the compute time from measurement to command (wall
#: clock) and the CPU time this thread spent on it (the difference is time spent waiting for a
#: CPU: large on a shared machine), all [s], miss (1: the command left after the next tick's
#: deadline) and lost (1: the tick's measurement never came; its row has only tick, t and
#: lost, the rest empty).
TIMING_COLUMNS = (
    "tick", "t", "wake_late", "period", "read_wait", "compute", "cpu", "miss", "lost",
)  # fmt: skip


class DeadlineClock:
    """Sleep until absolute deadlines t_0 + k·Ts.

    Args:
        Ts: period [s].
        spin: busy-wait this long before each deadline [s] (0: sleep only; a spin trades
            one core's time for wake-up jitter).
    """

    def __init__(self, Ts: float, spin: float = 0.0):
        self.Ts_ns = round(Ts * 1e9)
        self.spin_ns = round(spin * 1e9)
        self.t0_ns = time.perf_counter_ns()

    def start(self) -> None:
        """Tick 0's deadline is now."""
        self.t0_ns = time.perf_counter_ns()

    def deadline_ns(self, k: int) -> int:
        return self.t0_ns + k * self.Ts_ns

    def sleep_until(self, k: int) -> int:
        """Sleep until tick k's deadline (return at once if it has passed); returns now [ns]."""
        target = self.deadline_ns(k)
        now = time.perf_counter_ns()
        coarse = target - self.spin_ns - now
        if coarse > 0:
            time.sleep(coarse * 1e-9)
        now = time.perf_counter_ns()
        while now < target:
            now = time.perf_counter_ns()
        return now


def realtime_setup(priority: int | None, cpus: set[int] | None) -> list[str]:
    """Ask the OS for SCHED_FIFO at ``priority`` and CPU affinity ``cpus``; returns what
    was done or refused, one line each (the caller prints them; a refusal is not an error)."""
    notes = []
    if priority is not None:
        if not hasattr(os, "sched_setscheduler"):
            notes.append("real-time priority: not available on this OS; normal priority")
        else:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
                notes.append(f"real-time priority: SCHED_FIFO {priority}")
            except (PermissionError, OSError) as e:
                notes.append(
                    f"real-time priority: SCHED_FIFO {priority} refused ({e.strerror}); "
                    "running at normal priority (needs CAP_SYS_NICE, or an rtprio limit in "
                    "/etc/security/limits.conf)"
                )
    if cpus:
        if not hasattr(os, "sched_setaffinity"):
            notes.append("CPU affinity: not available on this OS")
        else:
            try:
                os.sched_setaffinity(0, cpus)
                notes.append(f"CPU affinity: {sorted(cpus)}")
            except (PermissionError, OSError) as e:
                notes.append(f"CPU affinity {sorted(cpus)} refused ({e.strerror})")
    return notes


def timing_summary(
    period: FloatArray,
    compute: FloatArray,
    miss: FloatArray,
    Ts: float,
    cpu: FloatArray | None = None,
) -> dict[str, object]:
    """Percentiles of |period - Ts| (jitter), of the compute time and of its CPU time [s],
    and the deadline misses."""
    jitter = np.abs(period[np.isfinite(period)] - Ts)
    pct = (50, 90, 99, 99.9)
    out: dict[str, object] = {
        "ticks": int(miss.size),
        "deadline_misses": int(np.sum(miss > 0)),
        "misses_per_10000": float(1e4 * np.sum(miss > 0) / max(miss.size, 1)),
    }
    if jitter.size:
        out["jitter_percentiles_s"] = {str(p): float(np.percentile(jitter, p)) for p in pct}
        out["jitter_max_s"] = float(jitter.max())
    if compute.size:
        out["compute_percentiles_s"] = {str(p): float(np.percentile(compute, p)) for p in pct}
        out["compute_max_s"] = float(compute.max())
    if cpu is not None and cpu.size:
        out["cpu_percentiles_s"] = {str(p): float(np.percentile(cpu, p)) for p in pct}
        out["cpu_max_s"] = float(cpu.max())
    return out
