"""How low DE's error can go on a robot's seven-stage run: DE (Eq. 9) fed the simulator's true
link states, with the measured motor angle, and then with the measured link angle too.

    python benchmarks/de_floor.py [ROBOT ...]   (default: arm3 panda tilt3)

What is left with the true q, q̇, q̈ and the measured θ is the motor encoder's quantisation
through K; with the measured q as well, the link encoder's quantisation through K, which no
filter of q̈ removes and only a filter of q (the arm filter's q̂, better still the smoother's)
can reduce. Prints DE's RMS and max error against the true τ_ext [N·m] per joint; seed 0.
"""

from __future__ import annotations

import argparse

import numpy as np

from sea_multilink import SeaRobot
from sea_multilink.estimation.observers import direct_estimate
from sea_multilink.experiments.scenarios import run_scenario, seven_stage


def floors(robot: SeaRobot) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(RMS, max) of DE's error per joint for each choice of inputs."""
    log = run_scenario(robot, seven_stage(robot), seed=0).log
    truth = log.truth
    assert truth is not None
    cases = {
        "true q, q̇, q̈, θ": (truth.q, truth.theta),
        "true q, q̇, q̈; measured θ": (truth.q, log.theta),
        "true q̇, q̈; measured q, θ": (log.q, log.theta),
    }
    out = {}
    for label, (q, theta) in cases.items():
        dq, ddq, N = truth.dq, truth.ddq, len(q)
        tau = np.array([direct_estimate(robot, q[k], dq[k], ddq[k], theta[k]) for k in range(N)])
        err = tau - truth.tau_ext
        out[label] = (np.sqrt(np.mean(err**2, axis=0)), np.abs(err).max(axis=0))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("robots", nargs="*", default=["arm3", "panda", "tilt3"])
    args = p.parse_args()
    for name in args.robots:
        robot = SeaRobot.from_yaml(name, calibrated=False)
        print(f"#### {name}, seven-stage, seed 0: DE error [N·m], RMS / max per joint\n")
        print("| inputs | " + " | ".join(robot.joint_names) + " |")
        print("|---|" + "---|" * robot.n)
        for label, (rms, mx) in floors(robot).items():
            cells = " | ".join(f"{r:.4f} / {m:.3f}" for r, m in zip(rms, mx, strict=True))
            print(f"| {label} | {cells} |")
        print()


if __name__ == "__main__":
    main()
