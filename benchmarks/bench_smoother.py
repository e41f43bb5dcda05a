"""Cost of the offline RTS smoother (`estimate --smooth`) per tick, and its memory, on a robot.

    python benchmarks/bench_smoother.py [--robot panda] [--seconds 20] [--block 1024]

Simulates ``--seconds`` of the robot's excitation, then runs ``estimate_log`` with the arm
filter three ways on that log: the forward pass alone, the forward pass recording for the
smoother, and the smoothing itself (``ArmEKF.smooth``: every block replayed from its
checkpoint, then the backward pass). Prints µs per tick of each and the recording's memory
(measured with tracemalloc: what the forward pass keeps per tick, and the peak during the
smoothing), then the figures for an hour-long log at the robot's rate, extrapolated linearly
(the cost per tick does not depend on the log's length: the per-tick memory is the log's
measurements, the rest one block's replay). Beside it, as the anchor timed in the same run,
one Pinocchio RNEA. Times are the thread's CPU time (``time.thread_time``: the time spent
waiting for a core of the shared machine is not counted). Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
import pinocchio as pin

from sea_multilink import SeaRobot
from sea_multilink.estimation.estimator import (
    EstimatorSettings,
    OnlineEstimator,
    measurements_of,
)
from sea_multilink.experiments.scenarios import excitation, run_scenario


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default="panda")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--block", type=int, default=1024)
    args = p.parse_args()
    robot = SeaRobot.from_yaml(args.robot, calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=args.seconds)).log
    N = log.n_ticks
    settings = EstimatorSettings.from_config(robot, filter="arm")
    at = measurements_of(log)

    def forward(record: bool) -> tuple[OnlineEstimator, float]:
        est = OnlineEstimator(robot, settings, record=record)
        if est.arm is not None:
            est.arm.block = args.block
        t0 = time.thread_time()
        for k in range(N):
            est.step(at(k))
        return est, (time.thread_time() - t0) / N * 1e6

    forward(False)  # warm-up: numba's kernels loaded
    _, fwd_us = forward(False)
    est, rec_us = forward(True)
    assert est.arm is not None
    t0 = time.thread_time()
    xs = est.arm.smooth()
    smooth_us = (time.thread_time() - t0) / N * 1e6
    assert xs.shape == (N, robot.n, 4) and np.isfinite(xs).all()
    del est
    tracemalloc.start()  # memory in a pass of its own (tracemalloc slows numpy down)
    est, _ = forward(True)
    kept, _ = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    assert est.arm is not None
    est.arm.smooth()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    model, data = robot.model, robot.model.createData()
    q = pin.neutral(model)
    t0 = time.thread_time()
    for _ in range(2000):
        pin.rnea(model, data, q, q * 0, q * 0)
    rnea_us = (time.thread_time() - t0) / 2000 * 1e6
    hour = 3600.0 / robot.config.Ts
    print(f"robot {args.robot}, {N} ticks ({args.seconds:g} s), block {args.block}")
    print(f"{'':40s} {'µs/tick':>9s} {'1 h log':>10s}")
    print(f"{'forward pass (not recording)':40s} {fwd_us:9.1f} {fwd_us * hour * 1e-6:9.0f} s")
    print(f"{'forward pass, recording':40s} {rec_us:9.1f} {rec_us * hour * 1e-6:9.0f} s")
    sm = "smoothing (replay + backward)"
    print(f"{sm:40s} {smooth_us:9.1f} {smooth_us * hour * 1e-6:9.0f} s")
    total = rec_us + smooth_us
    print(f"{'estimate --smooth in all':40s} {total:9.1f} {total * hour * 1e-6:9.0f} s")
    print(
        f"memory kept by the recording: {kept / N:.0f} B per tick "
        f"({kept / N * hour / 1e9:.2f} GB for 1 h); peak while smoothing "
        f"{(peak - kept) / 1e6:.1f} MB above it"
    )
    print(f"anchor: Pinocchio RNEA {rnea_us:.2f} µs")


if __name__ == "__main__":
    main()
