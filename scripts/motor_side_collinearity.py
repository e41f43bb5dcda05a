"""How well the motor side can separate a joint's spring torque from its motor's inertia
(docs/identification.md, the UR5's wrist roll).

    PYTHONPATH=. python scripts/motor_side_collinearity.py [ROBOT]

K is identified from τ_m = J_m θ̈ + f_v θ̇ + f_c sign θ̇ + K(θ − q) (identification/
motor_dynamics.py). Per joint this prints, on the simulator's true states of one optimised
excitation (the benchmark's: 3 iterations, 22 s, seeds 0 and 1), the standard deviations of
K(θ − q) and of J_m θ̈ [N·m] and their correlation: a spring torque small against J_m θ̈ and
correlated with θ̈ (a light link's spring torque is mostly its own inertial torque) leaves K
poorly determined.
"""

from __future__ import annotations

import sys

import numpy as np

from sea_multilink.experiments.identification_runs import run_excitation
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.robot import SeaRobot


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "ur5"
    robot = SeaRobot.from_yaml(name, calibrated=False)
    exc = optimize_excitation(robot, maxiter=3, seed=0, duration=22.0)
    log = run_excitation(robot, exc.scenario(), seed=1).log
    assert log.truth is not None
    t, truth = log.t, log.truth
    print(f"{name}: one excitation (cond {exc.cond:.3g}), true states")
    print("| joint | std of K(θ − q) [N·m] | std of J_m θ̈ [N·m] | corr(θ − q, θ̈) |")
    print("|---|---|---|---|")
    for j, joint in enumerate(robot.joint_names):
        spring = robot.K[j] * (truth.theta[:, j] - truth.q[:, j])
        ddtheta = np.gradient(np.gradient(truth.theta[:, j], t), t)
        corr = float(np.corrcoef(spring, ddtheta)[0, 1])
        print(
            f"| {joint} | {spring.std():.4g} | {robot.J_m[j] * ddtheta.std():.4g} | {corr:+.2f} |"
        )


if __name__ == "__main__":
    main()
