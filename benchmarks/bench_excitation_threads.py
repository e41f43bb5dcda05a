"""The excitation optimiser's cost per evaluation on OpenBLAS's default threads against one
(docs/identification.md, "Collisions": why ``optimize_excitation`` limits BLAS to one thread).

    PYTHONPATH=. python benchmarks/bench_excitation_threads.py [ROBOT] [--calls N]

One evaluation is ``excitation_cond``: the condition number of the robot's column-scaled
base regressor at the optimiser's instants (560 x 50 on the Panda), what each step of
``optimize_excitation``'s L-BFGS-B computes many times. Timed alternately with the default
BLAS threads and inside ``threadpool_limits(1)``, three pairs, median wall time per call, beside
the anchor timed in the same run: 1000 calls of Pinocchio's RNEA on the same model. The two
condition numbers must be equal (checked: the script exits 1 if not). Not a test: no time is
asserted; the machine's load is printed (the gap grows with it).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_info, threadpool_limits

from sea_multilink import SeaRobot
from sea_multilink.identification.excitation import _series, excitation_cond
from sea_multilink.identification.link_dynamics import base_parameters
from sea_multilink.motion.scenario import home_pose, pose_with_room


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("robot", nargs="?", default="panda")
    ap.add_argument("--calls", type=int, default=20, help="evaluations per timing")
    args = ap.parse_args()
    robot = SeaRobot.from_yaml(args.robot, calibrated=False)
    n, harmonics, f0, points = robot.n, 5, 0.2, 80
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-0.1, 0.1, (n, harmonics)), rng.uniform(-0.1, 0.1, (n, harmonics))
    w = 2 * np.pi * f0 * np.arange(1, harmonics + 1)
    t = np.linspace(0.0, 1.0 / f0, points, endpoint=False)
    q, dq, ddq = _series(a, b, w, t)
    q = q + pose_with_room(robot, home_pose(robot))
    base = base_parameters(robot) if n > 1 else None

    def per_call() -> tuple[float, float]:
        t0 = time.perf_counter()
        for _ in range(args.calls):
            c = excitation_cond(robot, q, dq, ddq, base)
        return (time.perf_counter() - t0) / args.calls, c

    per_call()  # warm-up
    default, one, conds = [], [], set()
    for _ in range(3):
        d, c1 = per_call()
        with threadpool_limits(limits=1, user_api="blas"):
            s, c2 = per_call()
        default.append(d)
        one.append(s)
        conds |= {c1, c2}
    data = robot.model.createData()
    qa, va = pin.neutral(robot.model), np.zeros(n)
    t0 = time.perf_counter()
    for _ in range(1000):
        pin.rnea(robot.model, data, qa, va, va)
    anchor = (time.perf_counter() - t0) / 1000
    blas = ", ".join(
        f"{i['internal_api']} {i['num_threads']}"
        for i in threadpool_info()
        if i["user_api"] == "blas"
    )
    print(f"{args.robot}: {len(q)} instants, BLAS threads by default: {blas}; "
          f"load average {os.getloadavg()[0]:.1f}")  # fmt: skip
    d, s = statistics.median(default), statistics.median(one)
    print(f"excitation_cond per call: default threads {1e3 * d:.2f} ms, one thread "
          f"{1e3 * s:.2f} ms ({d / s:.2f} x); RNEA anchor {1e6 * anchor:.2f} µs "
          f"({d / anchor:.0f} / {s / anchor:.0f} anchors)")  # fmt: skip
    if len(conds) != 1:
        print(f"condition numbers differ: {sorted(conds)}", file=sys.stderr)
        return 1
    print(f"condition number {conds.pop():.6g} both ways")
    return 0


if __name__ == "__main__":
    sys.exit(main())
