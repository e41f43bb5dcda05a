"""Cost of the offline RTS smoother (`estimate --smooth`) per tick, and its memory, on a robot.

    python benchmarks/bench_smoother.py [--robot panda] [--seconds 20] [--block 1024] [--split]

Simulates ``--seconds`` of the robot's excitation, then runs ``estimate_log`` with the arm
filter three ways on that log: the forward pass alone, the forward pass recording for the
smoother, and the smoothing itself (``ArmEKF.smooth``: every block replayed from its
checkpoint, then the backward pass); then ``estimate_log(..., smooth=True, signals=True)``,
the pass ``estimate --smooth`` runs (the estimator's step with the recording, the smoothing,
DE on the smoothed states, the observers over the recorded terms, the offline fields) and
the observers' gain search after it (``with_matched_observers``), and the pass without
what it spends once (building the estimator, timed on its own: on a 6 s log it is about a
tenth of the pass, on an hour nothing). Prints µs per tick of each
and the recording's memory
(measured with tracemalloc: what the forward pass keeps per tick, and the peak during the
smoothing), then the figures for an hour-long log at the robot's rate, extrapolated linearly
(the cost per tick does not depend on the log's length: the per-tick memory is the log's
measurements, the rest one block's replay). Beside it, as the anchor timed in the same run,
one Pinocchio RNEA. Times are the thread's CPU time (``time.thread_time``: the time spent
waiting for a core of the shared machine is not counted). ``--split`` runs the pass once more
with a CPU-time counter around each part (the arm filter's tick, the input gate, the
observers' model terms and their recording, MOB and RTOB per tick, the smoothing, DE,
the offline fields; nested where one calls the other; the
counters' own calls cost about 1 µs each) and prints µs per tick of each, the rest being the
estimator's and the pass's own Python. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import functools
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from sea_multilink import SeaRobot
from sea_multilink.estimation import estimator, observers, torque_estimators
from sea_multilink.estimation.arm_ekf import ArmEKF
from sea_multilink.estimation.estimator import (
    EstimatorSettings,
    OnlineEstimator,
    estimate_log,
    measurements_of,
)
from sea_multilink.estimation.tuning import with_matched_observers
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.inputs.gating import InputGate

#: (class or module, attribute, label) of the parts ``--split`` times
PARTS: tuple[tuple[Any, str, str], ...] = (
    (estimator.OnlineEstimator, "step", "the estimator's step, of which:"),
    (ArmEKF, "tick", "  the arm filter's tick (+ recording)"),
    (InputGate, "apply", "  the input gate"),
    (torque_estimators.ObserverEstimator, "update", "  MOB and RTOB ticks"),
    (torque_estimators.DirectEstimator, "update", "DE"),
    (InputGate, "command", "the gate told the command"),
    (torque_estimators.TorqueInputs, "link_terms", "the observers' model terms"),
    (observers.ObserverSignals, "record", "their recording"),
    (ArmEKF, "smooth", "the smoothing (replay + backward)"),
    (estimator, "estimates_of_run", "the offline fields"),
)


def split(run: Callable[[], Any], N: int) -> list[tuple[str, float]]:
    """µs of CPU per tick in each of :data:`PARTS` during ``run()``, and in all."""
    spent = dict.fromkeys((label for *_, label in PARTS), 0.0)
    originals = [(owner, name, getattr(owner, name)) for owner, name, _ in PARTS]

    def timed(f: Callable[..., Any], label: str) -> Callable[..., Any]:
        @functools.wraps(f)
        def g(*args: Any, **kwargs: Any) -> Any:
            t0 = time.thread_time()
            try:
                return f(*args, **kwargs)
            finally:
                spent[label] += time.thread_time() - t0

        return g

    for owner, name, label in PARTS:
        setattr(owner, name, timed(getattr(owner, name), label))
    try:
        t0 = time.thread_time()
        run()
        total = time.thread_time() - t0
    finally:
        for owner, name, f in originals:
            setattr(owner, name, f)
    return [(label, v / N * 1e6) for label, v in spent.items()] + [("in all", total / N * 1e6)]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default="panda")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--block", type=int, default=1024)
    p.add_argument("--split", action="store_true", help="time the parts of the pass too")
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

    forward(False)  # warm-up: numba's kernels loaded (the smoother's too)
    estimate_log(robot, log.ticks(0, min(N, 200)), settings, smooth=True, signals=True)
    _, fwd_us = forward(False)
    est, rec_us = forward(True)
    assert est.arm is not None
    t0 = time.thread_time()
    xs = est.arm.smooth()
    smooth_us = (time.thread_time() - t0) / N * 1e6
    assert xs.shape == (N, robot.n, 4) and np.isfinite(xs).all()
    del est
    t0 = time.thread_time()
    one = estimate_log(robot, log, settings, smooth=True, signals=True)
    pass_us = (time.thread_time() - t0) / N * 1e6
    t0 = time.thread_time()
    with_matched_observers(robot, log, one)
    search_us = (time.thread_time() - t0) / N * 1e6
    # what the pass spends once, not per tick: building the estimator (scipy's expm of each
    # joint's process model, ...); median of 3
    builds = []
    for _ in range(3):
        t0 = time.thread_time()
        OnlineEstimator(robot, settings, record=True, live_sensors=True)
        builds.append(time.thread_time() - t0)
    build_s = sorted(builds)[1]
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
    print(f"{'recorded pass + smoothing':40s} {total:9.1f} {total * hour * 1e-6:9.0f} s")
    for name, us in (
        ("estimate_log(smooth, signals): the pass", pass_us),
        ("... then the observers' gain search", search_us),
    ):
        print(f"{name:40s} {us:9.1f} {us * hour * 1e-6:9.0f} s")
    per_tick = pass_us - build_s / N * 1e6
    print(
        f"{'... the pass without its start':40s} {per_tick:9.1f} "
        f"{per_tick * hour * 1e-6 + build_s:9.0f} s   (building the estimator, once per "
        f"pass: {build_s * 1e3:.0f} ms = {build_s / N * 1e6:.1f} µs per tick of this log)"
    )
    print(
        f"memory kept by the recording: {kept / N:.0f} B per tick "
        f"({kept / N * hour / 1e9:.2f} GB for 1 h); peak while smoothing "
        f"{(peak - kept) / 1e6:.1f} MB above it"
    )
    if args.split:
        parts = split(lambda: estimate_log(robot, log, settings, smooth=True, signals=True), N)
        print("the pass, µs of CPU per tick in each part:")
        for label, us in parts:
            print(f"  {label:40s} {us:9.1f}")
    print(f"anchor: Pinocchio RNEA {rnea_us:.2f} µs")


if __name__ == "__main__":
    main()
