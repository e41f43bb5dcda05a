"""Timing of the rig loop at the robot's Ts with the full online estimator, over UDP to
``rig-sim`` running as a separate process on 127.0.0.1 (docs/rig.md).

    python benchmarks/bench_rig.py [--robot paper_rig] [--ticks 10000] [--spin 0]
                                   [--rt-priority P] [--cpus 1] [--sim-cpus 0]

The runner runs the excitation experiment in real time (absolute deadlines) for ``--ticks``
ticks: every tick reads the measurement datagram, runs the estimator (EKF bank, DE, MOB,
RTOB, differentiation), the motor PD, the safety guards, sends the command and streams the
log. Printed: the period jitter |T_k - Ts| and compute-time percentiles, how late the loop
woke, and deadline misses (the command left after the next tick's deadline) per 10 000
ticks. Anchors timed in the same run: the same deadline loop with no work at all (the OS's
own wake-up jitter on this machine, now), one Pinocchio RNEA, and the estimator's step alone.
The load average is printed beside: on a shared machine the figures move with it.
Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from sea_multilink import SeaRobot
from sea_multilink.estimation.estimator import OnlineEstimator, measurements_of
from sea_multilink.experiments.plans import plan
from sea_multilink.log import read_log
from sea_multilink.rig.driver import DeviceDescription
from sea_multilink.rig.runner import RunnerSettings, run_experiment
from sea_multilink.rig.timing import DeadlineClock, timing_summary
from sea_multilink.rig.udp_driver import UdpDriver

ROOT = Path(__file__).resolve().parents[1]
PCT = ("50", "90", "99", "99.9")


def start_rig_sim(robot: str, cpus: str | None) -> tuple[subprocess.Popen[str], int]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    pin = ["--cpus", cpus] if cpus else []
    proc = subprocess.Popen(
        [sys.executable, "-m", "sea_multilink", "rig-sim", robot, "--port", "0",
         "--experiment", "excitation", *pin],
        stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, env=env, text=True,
    )  # fmt: skip
    assert proc.stderr is not None
    for line in proc.stderr:
        m = re.search(r"on udp://127\.0\.0\.1:(\d+)", line)
        if m:
            return proc, int(m.group(1))
    raise RuntimeError("rig-sim did not start")


def bare_loop(Ts: float, ticks: int, spin: float) -> dict[str, object]:
    """The deadline loop with no work: period jitter and misses of sleeping alone."""
    clock = DeadlineClock(Ts, spin)
    clock.start()
    wakes = np.empty(ticks, dtype=np.int64)
    for k in range(ticks):
        wakes[k] = clock.sleep_until(k)
    done = np.array([clock.deadline_ns(k) + clock.Ts_ns for k in range(ticks)])
    period = np.diff(wakes) * 1e-9
    return timing_summary(period, np.zeros(ticks), (wakes > done).astype(float), Ts)


def row(name: str, s: dict[str, object], key: str) -> str:
    p = s[key]
    assert isinstance(p, dict)
    vals = " ".join(f"{p[q] * 1e6:8.0f}" for q in PCT)
    mx = s.get(key.replace("percentiles", "max"), float("nan"))
    return f"{name:<34} {vals} {float(mx) * 1e6:9.0f}"  # type: ignore[arg-type]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default="paper_rig")
    p.add_argument("--ticks", type=int, default=10_000)
    p.add_argument("--spin", type=float, default=0.0, help="busy-wait before a deadline [s]")
    p.add_argument("--rt-priority", type=int, default=None)
    p.add_argument("--cpus", default=None, help="CPU affinity, e.g. 1")
    p.add_argument("--sim-cpus", default=None, help="rig-sim's CPU affinity, e.g. 0")
    args = p.parse_args()
    robot = SeaRobot.from_yaml(args.robot)
    Ts = robot.config.Ts
    experiment = plan(robot, "excitation", duration=args.ticks * Ts + 1.0)
    cpus = frozenset(int(c) for c in args.cpus.split(",")) if args.cpus else None
    settings = RunnerSettings(
        realtime=True, spin=args.spin, priority=args.rt_priority, cpus=cpus,
        max_duration=args.ticks * Ts,
    )  # fmt: skip
    load0 = os.getloadavg()
    proc, port = start_rig_sim(args.robot, args.sim_cpus)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            drv = UdpDriver(DeviceDescription.of(robot), f"udp://127.0.0.1:{port}",
                            start_timeout=60)  # fmt: skip
            run = run_experiment(robot, drv, experiment, Path(tmp) / "log.csv", settings)
            log = read_log(run.log, robot, ts_tolerance=None)
            timing = np.genfromtxt(run.timing, delimiter=",", skip_header=1)
    finally:
        proc.kill()
        proc.wait()
    late = timing[:, 2]
    bare = bare_loop(Ts, args.ticks, args.spin)
    # anchors: one RNEA, and the estimator alone over the recorded ticks
    q = np.zeros(robot.n)
    data = robot.model.createData()
    t0 = time.perf_counter()
    for _ in range(2000):
        pin.rnea(robot.model, data, q, q, q)
    rnea_us = (time.perf_counter() - t0) / 2000 * 1e6
    at = measurements_of(log)
    est = OnlineEstimator(robot)
    for k in range(200):
        est.step(at(k))
    reps = []
    for _ in range(3):
        est = OnlineEstimator(robot)
        t0 = time.perf_counter()
        for k in range(log.n_ticks):
            est.step(at(k))
        reps.append((time.perf_counter() - t0) / log.n_ticks * 1e6)
    load1 = os.getloadavg()
    s = run.timing_summary
    print(
        f"robot {args.robot}, Ts = {Ts * 1e3:g} ms, {run.ticks} ticks ({run.stop_reason}), "
        f"UDP to rig-sim on 127.0.0.1, full estimator, spin {args.spin * 1e6:.0f} µs, "
        f"runner CPUs {args.cpus or 'any'}, rig-sim CPUs {args.sim_cpus or 'any'}"
    )
    for note in run.notes:
        print(note)
    print(f"load average before / after: {load0[0]:.1f} / {load1[0]:.1f} "
          f"on {os.cpu_count()} CPUs (shared machine: the figures move with the load)")  # fmt: skip
    print(f"{'[µs]':<34} {'p50':>8} {'p90':>8} {'p99':>8} {'p99.9':>8} {'max':>9}")
    print(row("rig loop: period jitter |T - Ts|", s, "jitter_percentiles_s"))
    print(row("rig loop: compute (read -> command)", s, "compute_percentiles_s"))
    print(row("rig loop: CPU time of that compute", s, "cpu_percentiles_s"))
    lp = {q_: float(np.percentile(late, float(q_))) for q_ in PCT}
    print(
        row(
            "rig loop: woke late by",
            {"w_percentiles": lp, "w_max": float(late.max())},
            "w_percentiles",
        )
    )
    print(row("anchor: bare deadline loop, jitter", bare, "jitter_percentiles_s"))
    print(
        f"deadline misses per 10 000 ticks: rig loop {s['misses_per_10000']:.1f} "
        f"({s['deadline_misses']} of {s['ticks']}), bare loop {bare['misses_per_10000']:.1f}"
    )
    print(
        f"anchor: Pinocchio RNEA {rnea_us:.1f} µs; estimator step alone "
        f"{statistics.median(reps):.1f} µs (median of 3 passes over the run's ticks; filter "
        f"{est.settings.filter}, offset {est.settings.offset}, sweeps {est.settings.sweeps})"
    )
    c = run.counters
    print(f"packets: accepted {c['accepted']}, lost {c['lost']}, dropped "
          f"{sum(v for k, v in c.items() if k.startswith('dropped'))}")  # fmt: skip


if __name__ == "__main__":
    main()
