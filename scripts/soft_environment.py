"""How soft an environment the resonance-ratio loop with DE can press, one joint (docs/control.md).

    PYTHONPATH=. python scripts/soft_environment.py [--bundled]

The paper's rig (configs/paper_rig.yaml: its link, motor, friction, sensors and estimator)
with its spring stiffened to put ω_link Ts at each column's value and its plate softened to
put K/K_env at each row's. Each cell: the largest pole location p (units of ω_link, on the
design's ladder ``loop_analysis.POLE_LADDER``) whose linearised sampled loop of the force step
(``linearise_force_step``) decays at ≥ 2 rad/s, and in brackets the largest Re s [rad/s] at
the paper's p = 1; "none" where no rung does. The step is 5 N·m from 0.5 N·m (the force
step's), smaller on the softest plates (0.05 rad × K_env) so that the plate's penetration stays
small; a cell whose operating point saturates the motor would say nothing and is refused.
First (alone with ``--bundled``), where each bundled robot's force step sits: its force joint's
K/K_env (the design's, ``force_step.SeenEnvironment``) and ω_link Ts at the pressing pose.
"""

from __future__ import annotations

import math
import sys

from sea_multilink.config import bundled_names
from sea_multilink.control.force import ForceControlSettings
from sea_multilink.experiments.force_step import force_step_scenario
from sea_multilink.experiments.loop_analysis import (
    DECAY_MARGIN,
    POLE_LADDER,
    linearise_force_step,
)
from sea_multilink.robot import SeaRobot

OMEGA_TS = (0.054, 0.1, 0.19, 0.3)
STIFFNESS_RATIOS = (1.0, 5.0, 10.0, 20.0, 50.0, 100.0, 360.0)


def variant(rig: SeaRobot, omega_ts: float, ratio: float) -> SeaRobot:
    """The rig with K [N·m/rad] giving ω_link Ts = omega_ts and the plate giving K/K_env = ratio
    (K_env as the force step designs it, at the contact pose)."""
    cfg = rig.config
    J = float(rig.mass_matrix(rig.neutral())[0, 0])  # constant on the rig
    K = (omega_ts / cfg.Ts) ** 2 * J
    K_env = float(force_step_scenario(rig).K_env[0])  # linear in the plate's stiffness
    joint = cfg.joints[0].model_copy(update={"stiffness": K})
    k = cfg.contacts[0].stiffness * (K / ratio) / K_env
    contact = cfg.contacts[0].model_copy(update={"stiffness": k})
    return SeaRobot(cfg.model_copy(update={"joints": [joint], "contacts": [contact]}))


def fastest_stable(robot: SeaRobot, step: float) -> tuple[str, float]:
    re1 = float("nan")
    best = "none"
    for p in POLE_LADDER:
        lin = linearise_force_step(
            robot, settings=ForceControlSettings(poles=(p, p, p, p)), step=step, preload=step / 10
        )
        if not lin.valid:
            raise SystemExit(f"{robot.config.name}: the operating point saturates {lin.saturated}")
        re = float(lin.dominant_pole.real)
        if p == POLE_LADDER[0]:
            re1 = re
        if re <= -DECAY_MARGIN:
            best = f"{p:g}"
            break
    return best, re1


def bundled_positions() -> None:
    print("| robot | force joint | K/K_env | ω_link Ts |")
    print("|---|---|---|---|")
    for name in bundled_names():
        robot = SeaRobot.from_yaml(name)
        sc = force_step_scenario(robot)
        j = sc.joint
        w = math.sqrt(robot.K[j] / robot.mass_matrix(sc.q_press)[j, j]) * robot.config.Ts
        print(f"| {name} | {robot.joint_names[j]} | {robot.K[j] / sc.seen.K_env:.3g} | {w:.3g} |")


def main() -> None:
    bundled_positions()
    if "--bundled" in sys.argv[1:]:
        return
    print()
    rig = SeaRobot.from_yaml("paper_rig")
    print("| K/K_env | " + " | ".join(f"ω_l Ts = {w:g}" for w in OMEGA_TS) + " |")
    print("|---|" + "---|" * len(OMEGA_TS))
    for ratio in STIFFNESS_RATIOS:
        cells = []
        for w in OMEGA_TS:
            robot = variant(rig, w, ratio)
            K_env = float(robot.K[0]) / ratio
            best, re1 = fastest_stable(robot, min(5.0, 0.05 * K_env))
            cells.append(f"{best} ({re1:+.0f})")
        print(f"| {ratio:g} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
