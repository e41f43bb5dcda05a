"""Per-tick cost of the external torque estimators and the differentiation filter.

    python benchmarks/bench_observers.py [--ticks 20000]

For each bundled robot (``bundled_names()``: paper_rig, arm3, panda, tilt3, ...) prints the
cost in µs of one tick of DE (``direct_estimate`` with ``out=``), MOB and RTOB (``step`` with
``out=``, inputs checked, and ``step_unchecked``) and ``DifferentiationFilter.step`` (with
``out=``), on a smooth random trajectory. Best of three repetitions. Not a test: nothing is
asserted.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from sea_multilink import SeaRobot, bundled_names
from sea_multilink.estimation.differentiation import DifferentiationFilter
from sea_multilink.estimation.observers import (
    MomentumObserver,
    ReactionTorqueObserver,
    direct_estimate,
)


def per_tick_us(fn: Callable[[int], object], ticks: int, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for k in range(ticks):
            fn(k)
        best = min(best, time.perf_counter() - start)
    return best / ticks * 1e6


def bench(name: str, ticks: int) -> dict[str, float]:
    robot = SeaRobot.from_yaml(name)
    n, Ts = robot.n, robot.config.Ts
    rng = np.random.default_rng(0)
    t = np.arange(ticks)[:, None] * Ts
    w = rng.uniform(1.0, 6.0, n)
    q = 0.5 * np.sin(w * t)
    dq = 0.5 * w * np.cos(w * t)
    ddq = -0.5 * w**2 * np.sin(w * t)
    theta = q + 0.01 * rng.standard_normal((ticks, n))
    tau_sp = robot.K * (theta - q)
    out = np.empty(n)
    mob, rtob = MomentumObserver(robot, 40.0), ReactionTorqueObserver(robot, 40.0)
    diff = DifferentiationFilter(Ts, 25.0, n)
    triple = (np.empty(n), np.empty(n), np.empty(n))
    return {
        "DE": per_tick_us(
            lambda k: direct_estimate(robot, q[k], dq[k], ddq[k], theta[k], out), ticks
        ),
        "MOB": per_tick_us(lambda k: mob.step(q[k], dq[k], tau_sp[k], out), ticks),
        "MOB step_unchecked": per_tick_us(
            lambda k: mob.step_unchecked(q[k], dq[k], tau_sp[k]), ticks
        ),
        "RTOB": per_tick_us(lambda k: rtob.step(q[k], dq[k], tau_sp[k], out), ticks),
        "RTOB step_unchecked": per_tick_us(
            lambda k: rtob.step_unchecked(q[k], dq[k], tau_sp[k]), ticks
        ),
        "DiffFilter": per_tick_us(lambda k: diff.step(q[k], triple), ticks),
        "DiffFilter step_unchecked": per_tick_us(lambda k: diff.step_unchecked(q[k]), ticks),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ticks", type=int, default=20000, help="ticks per measurement")
    args = p.parse_args()
    rows = {name: bench(name, args.ticks) for name in bundled_names()}
    cols = list(next(iter(rows.values())))
    print(f"{'µs/tick':<10}" + "".join(f"{c:>18}" for c in cols))
    for name, r in rows.items():
        print(f"{name:<10}" + "".join(f"{r[c]:18.1f}" for c in cols))


if __name__ == "__main__":
    main()
