"""Which planned runs collide: every scenario a rig can follow, checked against the URDF's
collision geometry and the floor (sea_multilink/motion/collisions.py; docs/identification.md,
"Collisions").

    PYTHONPATH=. python scripts/plan_collisions.py panda ur5 z1 [CONFIG.yaml ...]

Prints, per robot, what is checked and, per scenario (seven-stage, excitation, the optimised
excitation of `excite`, calibration, calibration-arm, stiffness), the first collision or
"clear", and what the design changed to keep it clear (the excitation's centre and
amplitudes, the swings clipped). Exit 1 when any run collides.
"""

from __future__ import annotations

import sys
import time

from sea_multilink.experiments.identification_runs import stiffness_steps
from sea_multilink.experiments.scenarios import SCENARIOS
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.motion.collisions import check_plan, checker_for
from sea_multilink.motion.scenario import home_pose
from sea_multilink.robot import SeaRobot


def main(configs: list[str]) -> int:
    collided = 0
    print("| robot | run | length [s] | first collision | made clear by |")
    print("|---|---|---|---|---|")
    for cfg in configs:
        robot = SeaRobot.from_yaml(cfg, calibrated=False)
        home = home_pose(robot)
        print(f"<!-- {robot.config.name}: {checker_for(robot, home).describe()} -->", flush=True)
        for name in [*SCENARIOS, "excite (optimised)", "stiffness"]:
            if name in SCENARIOS:
                sc = SCENARIOS[name](robot)
            elif name == "stiffness":
                sc = stiffness_steps(robot)[0]
            else:
                sc = optimize_excitation(robot).scenario()
            t0 = time.perf_counter()
            hit, line = check_plan(robot, sc.reference, sc.duration, home, name)
            collided += hit is not None
            what = "clear" if hit is None else str(hit)
            if not checker_for(robot, home).checks:
                what = line.split(": ", 1)[1]
            how = sc.info.get("collisions") or sc.info.get("clipped") or ""
            if isinstance(how, dict):  # the joints whose swings were clipped [rad]
                how = "swings clipped to " + ", ".join(f"{k} {v}" for k, v in how.items())
            print(f"| {robot.config.name} | {name} | {sc.duration:.0f} | {what} | {how} |",
                  flush=True)  # fmt: skip
            print(f"<!-- checked in {time.perf_counter() - t0:.1f} s -->", flush=True)
    return 1 if collided else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:] or ["panda", "ur5", "z1"]))
