"""What ``sea-multilink estimate --smooth`` costs on a long log, phase by phase, one pass
against windows on several cores, and how far the windows' numbers are from one pass's.

    python benchmarks/bench_long_log.py [--robot panda] [--seconds 240] [--jobs N] [--window S]

Simulates ``--seconds`` of the robot's excitation (not timed) and writes it as a CSV log,
then times what ``estimate`` does with it: reading the log (and, of it, the check of every
line's cell count); the estimator with the arm filter and the RTS smoother in one pass
(``estimate_log``) and in windows on ``--jobs`` worker processes (``estimate_log_parallel``,
default every core, windows of ``--window`` seconds, default the log split in one window per
job); the observers' gain matching and
rerun (``with_matched_observers``, from the observers' terms the pass recorded, as
``estimate`` does); writing the estimates as CSV and as ``.npz``. Each phase's wall time
and the CPU time it used (this process's; n/a for the windows, whose worker processes are
not yet reaped when the phase ends), per tick and extrapolated linearly to an hour-long log
at the robot's rate (every phase's cost per tick does not depend on the log's length).
Then the largest difference between the windows' estimates and the one pass's, per
field. Beside it, as the anchor timed in the same run, one Pinocchio RNEA; and the machine's
load average before the run (on a shared machine the wall time of the windows needs free
cores). Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from sea_multilink import SeaRobot
from sea_multilink.estimation.estimates_file import write_estimates
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.estimation.parallel import available_cores, estimate_log_parallel
from sea_multilink.estimation.tuning import with_matched_observers
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.log import read_log, write_log
from sea_multilink.log.csv_reader import _check_row_lengths


def _cpu() -> float:
    """CPU seconds of this process and of its finished, reaped children."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _timed(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    w0, c0 = time.perf_counter(), _cpu()
    out = fn()
    return out, time.perf_counter() - w0, _cpu() - c0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default="panda")
    p.add_argument("--seconds", type=float, default=240.0)
    p.add_argument("--jobs", type=int, default=None)
    p.add_argument("--window", type=float, default=None)
    args = p.parse_args()
    jobs = available_cores() if args.jobs is None else args.jobs
    window = args.seconds / jobs if args.window is None else args.window
    load = os.getloadavg()[0]
    robot = SeaRobot.from_yaml(args.robot, calibrated=False)
    sim = run_scenario(robot, excitation(robot, duration=args.seconds)).log
    settings = EstimatorSettings.from_config(robot, filter="arm")
    rows: list[tuple[str, float, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        path = write_log(Path(tmp) / "log.csv", sim)
        log, wall, cpu = _timed(lambda: read_log(path, robot))
        rows.append(("read the log (CSV)", wall, cpu))
        with open(path) as f:
            n_cols = len(f.readline().split(","))
        _, wall, cpu = _timed(lambda: _check_row_lengths(path, n_cols, log.n_ticks + 1))
        rows.append(("... of which the cell-count check", wall, cpu))
        N = log.n_ticks
        one, wall, cpu = _timed(
            lambda: estimate_log(robot, log, settings, smooth=True, signals=True)
        )
        rows.append(("estimator + smoother, one pass", wall, cpu))
        cut, wall, cpu = _timed(
            lambda: estimate_log_parallel(
                robot, log, settings, smooth=True, jobs=jobs, window=window, signals=True
            )
        )
        rows.append((f"... in windows, {jobs} jobs", wall, float("nan")))  # workers: not reaped
        matched, wall, cpu = _timed(lambda: with_matched_observers(robot, log, one))
        rows.append(("observer gains matched, rerun", wall, cpu))
        _, wall, cpu = _timed(lambda: write_estimates(Path(tmp) / "est.csv", matched[0]))
        rows.append(("write the estimates, CSV", wall, cpu))
        _, wall, cpu = _timed(lambda: write_estimates(Path(tmp) / "est.npz", matched[0]))
        rows.append(("write the estimates, .npz", wall, cpu))
    model, data = robot.model, robot.model.createData()
    q = pin.neutral(model)
    t0 = time.thread_time()
    for _ in range(2000):
        pin.rnea(model, data, q, q * 0, q * 0)
    rnea_us = (time.thread_time() - t0) / 2000 * 1e6
    hour = 3600.0 / robot.config.Ts
    print(
        f"robot {args.robot}, {N} ticks ({args.seconds:g} s), filter arm + RTS smoother; "
        f"windows of {window:g} s; {available_cores()} cores, load average {load:.2f} before"
    )
    print(f"{'phase':34s} {'wall [s]':>9s} {'CPU [s]':>9s} {'µs/tick':>9s} {'1 h, wall':>10s}")
    for name, wall, cpu in rows:
        us = wall / N * 1e6
        print(f"{name:34s} {wall:9.2f} {cpu:9.2f} {us:9.1f} {us * hour * 1e-6:9.0f} s")
    # in the order of the phases above, without the part of one that is printed beside it
    wall_of = [wall for name, wall, _ in rows if not name.startswith("... of which")]
    read, one_pass, windowed, observers, csv, npz = wall_of
    for name, total in (
        ("estimate --smooth, CSV out (one pass)", read + one_pass + observers + csv),
        (f"estimate --smooth --jobs {jobs}, .npz out", read + windowed + observers + npz),
    ):
        print(f"{name:54s} {total / N * hour:9.0f} s for 1 h")
    print("windows against one pass, largest |difference| per field:")
    for name, ref in one.series.items():
        print(f"  {name:12s} {float(np.nanmax(np.abs(cut[name] - ref))):.1e}")
    print(f"anchor: Pinocchio RNEA {rnea_us:.2f} µs")


if __name__ == "__main__":
    main()
