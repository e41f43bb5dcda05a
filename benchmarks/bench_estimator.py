"""Cost per tick of the whole online estimator (all joint EKFs with offset propagation, DE,
MOB, RTOB and the differentiation baseline) for the bundled robots.

    python benchmarks/bench_estimator.py [--ticks 5000]

Each robot runs its excitation scenario (all joints moving, all sensors); the estimator's
``step`` is timed over the log's ticks after a warm-up (numba compilation excluded). Prints
µs per tick (median of 5 repetitions), the real-time factor at the robot's rate, and the
offset mode. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import statistics
import time

from sea_multilink import SeaRobot
from sea_multilink.estimation.estimator import EstimatorSettings, OnlineEstimator, measurements_of
from sea_multilink.experiments.scenarios import excitation, run_scenario


def bench(name: str, ticks: int, offset: str) -> tuple[float, int]:
    robot = SeaRobot.from_yaml(name, calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=ticks * robot.config.Ts)).log
    at = measurements_of(log)
    settings = EstimatorSettings.from_config(robot, offset=offset)
    est = OnlineEstimator(robot, settings)
    for k in range(200):  # warm-up (compilation, caches)
        est.step(at(k))
    runs = []
    for _ in range(5):
        est = OnlineEstimator(robot, settings)
        start = time.perf_counter()
        for k in range(log.n_ticks):
            est.step(at(k))
        runs.append((time.perf_counter() - start) / log.n_ticks)
    return statistics.median(runs) * 1e6, robot.n


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ticks", type=int, default=2000)
    args = p.parse_args()
    print(f"{'robot':<10} {'joints':>6} {'offset':>9} {'us/tick':>9} {'x real time':>12}")
    for name in ("paper_rig", "arm3", "panda"):
        for offset in ("measured", "model"):
            us, n = bench(name, args.ticks, offset)
            Ts = SeaRobot.from_yaml(name, calibrated=False).config.Ts
            print(f"{name:<10} {n:6d} {offset:>9} {us:9.1f} {Ts * 1e6 / us:11.1f}x")


if __name__ == "__main__":
    main()
