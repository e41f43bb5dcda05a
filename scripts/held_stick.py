"""Held motors that stick: the force step on init's Z1 at every rung of the pole ladder, linearised
with the position-held motors sliding and with those their friction holds stuck, against the
simulation (docs/control.md, "Held motors that stick").

    PYTHONPATH=. python scripts/held_stick.py

The Z1 (example-robot-data), configured by `init` into a temporary directory, the torque step with
rr+comp. Each row: the sliding loop's largest Re s and linearised overshoot
(``loop_analysis.linearise_force_step``), the stuck loop's (``held_stuck=True``: the held motors
whose Coulomb friction can supply what the step asks of them, ``loop_analysis.stuck_loop``) and
which motors it keeps stuck, the simulated step (overshoot, steady-state error) and which held
motors did not move in it during the step.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from sea_multilink.control.force import ForceControlSettings
from sea_multilink.experiments.force_step import force_step_scenario, run_force_step
from sea_multilink.experiments.loop_analysis import POLE_LADDER, linearise_force_step
from sea_multilink.robot import SeaRobot
from sea_multilink.scaffold import init_robot


def main() -> None:
    print(
        "| p | sliding: max Re s [rad/s] | overshoot [%] | stuck: max Re s [rad/s] | "
        "overshoot [%] | stuck in the linearisation | simulated overshoot [%] | "
        "steady-state err [%] | stuck in the simulation |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        res = init_robot("z1", "example-robot-data:z1_description/urdf/z1.urdf", Path(tmp))
        robot = SeaRobot.from_yaml(res.config)
        j = force_step_scenario(robot).joint
        names = robot.joint_names
        for p in POLE_LADDER:
            settings = ForceControlSettings(poles=(p,) * 4)
            free = linearise_force_step(robot, settings=settings)
            stuck = linearise_force_step(robot, settings=settings, held_stuck=True)
            run = run_force_step(robot, settings=settings, seed=0)
            t, theta, sc = run.result.log.t, run.result.log.truth.theta, run.scenario
            during = (t >= sc.t_step) & (t < sc.t_release)
            still = [k for k in range(robot.n) if k != j and np.ptp(theta[during, k]) <= 1e-9]
            m = run.metrics
            print(
                f"| {p:g} | {free.dominant_pole.real:+.2f} | {free.step_overshoot(j):.2f} | "
                f"{stuck.dominant_pole.real:+.2f} | {stuck.step_overshoot(j):.2f} | "
                f"{'+'.join(names[k] for k in stuck.locked)} | {m.overshoot:.2f} | "
                f"{m.steady_state_error:.2f} | {'+'.join(names[k] for k in still)} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
