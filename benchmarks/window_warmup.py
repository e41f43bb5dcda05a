"""How far the windows of ``estimate --jobs`` are from one pass, against the warm-up length.

    python benchmarks/window_warmup.py [--robot arm3] [--filter arm] [--smooth]
        [--seconds 8] [--window 2] [--warmups 0.25,0.5,1,2]

Simulates ``--seconds`` of the robot's excitation (seed 1), estimates it in one pass
(``estimate_log``) and in windows of ``--window`` seconds with each warm-up
(``estimate_log_parallel(..., jobs=1, overlap=warm-up)``: the same windows the worker
processes run), and prints the largest |difference| per series. Not a test: nothing is
asserted (tests/test_parallel_estimate.py asserts 1e-9 at the default warm-up).
"""

from __future__ import annotations

import argparse

import numpy as np

from sea_multilink import SeaRobot
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.estimation.parallel import estimate_log_parallel
from sea_multilink.experiments.scenarios import excitation, run_scenario

SHOWN = ("q", "dq", "ddq", "tau_de", "tau_mob", "nis")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robot", default="arm3")
    p.add_argument("--filter", default="arm", choices=("joint", "arm", "arm-dynamics"))
    p.add_argument("--smooth", action="store_true")
    p.add_argument("--seconds", type=float, default=8.0)
    p.add_argument("--window", type=float, default=2.0)
    p.add_argument("--warmups", default="0.25,0.5,1,2")
    args = p.parse_args()
    robot = SeaRobot.from_yaml(args.robot, calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=args.seconds), seed=1).log
    settings = EstimatorSettings.from_config(robot, filter=args.filter)
    one = estimate_log(robot, log, settings, smooth=args.smooth)
    print(
        f"{args.robot}, filter {args.filter}{' + smoother' if args.smooth else ''}, "
        f"{args.seconds:g} s excitation, windows of {args.window:g} s: largest |difference|"
    )
    print("| warm-up [s] | " + " | ".join(SHOWN) + " |")
    print("|---" * (len(SHOWN) + 1) + "|")
    for warmup in (float(w) for w in args.warmups.split(",")):
        cut = estimate_log_parallel(
            robot, log, settings, smooth=args.smooth, jobs=1, window=args.window, overlap=warmup
        )
        worst = [float(np.nanmax(np.abs(cut[k] - one[k]))) for k in SHOWN]
        print(f"| {warmup:g} | " + " | ".join(f"{w:.1e}" for w in worst) + " |")


if __name__ == "__main__":
    main()
