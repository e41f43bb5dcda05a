"""The force step when the controllers' model (calibrated) differs from the plant (docs/control.md,
"A model that differs from the plant").

    PYTHONPATH=. python scripts/model_mismatch.py

The rig and the xArm7 (example-robot-data, configured by `init` into a temporary directory), the
force joint's K as the controllers believe it scaled by 0.9 and 1.09 against the plant's. Each
row: whether the loop linearised at the plant's pose (where the true τ_ext meets the target,
``loop_analysis.operating_pose``) is saturated, as the design linearised it before 2026-12-17;
the poles the design picks now (at the loop's own equilibrium,
``loop_analysis.believed_operating_pose``) and its fastest rung; the share of the step the
linearised loop delivers at steady state against K/K̂; the simulated step with those poles
(overshoot, steady-state error, share of the step delivered between the last 0.2 s before the
step and the last 0.5 s of the hold).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from sea_multilink.control.force import ForceControlSettings
from sea_multilink.experiments.force_step import build_force_step, run_force_step
from sea_multilink.experiments.loop_analysis import (
    design_poles,
    linearise_force_step,
    linearise_loop,
    operating_pose,
)
from sea_multilink.robot import SeaRobot
from sea_multilink.scaffold import init_robot

SCALES = (0.9, 1.09)


def believing(robot: SeaRobot, joint: int, scale: float) -> SeaRobot:
    """``robot`` with the spring K of ``joint`` times ``scale``: the controllers' model."""
    K = robot.K.copy()
    K[joint] *= scale
    return robot.with_joint_values(stiffness=K)


def main() -> None:
    print(
        "| robot (force joint) | K̂/K | at the plant's pose | design now | delivered (lin.) | "
        "K/K̂ | overshoot [%] | steady-state err [%] | delivered (sim.) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        xarm = init_robot("xarm7", "example-robot-data:xarm_description/urdf/xarm7.urdf", Path(tmp))
        for plant in (
            SeaRobot.from_yaml("paper_rig", calibrated=False),
            SeaRobot.from_yaml(xarm.config),
        ):
            for scale in SCALES:
                sc, _, _ = build_force_step(plant)
                j = sc.joint
                believed = believing(plant, j, scale)
                sc, ctrl, sim = build_force_step(believed, plant=plant)
                t_op = 0.5 * (sc.t_step + sc.t_release)
                old = linearise_loop(ctrl, sim, operating_pose(sim, sc), t_op)
                before = (
                    f"saturated at {believed.joint_names[old.saturated[0]]}"
                    if old.saturated
                    else "valid"
                )
                design = design_poles(believed, plant=plant)
                if design.poles is None:
                    print(f"| {plant.config.name} | {scale:g} | {before} | NO poles | | | | | |")
                    continue
                p, re, _, os, _, _ = design.tried[0]
                settings = ForceControlSettings(poles=design.poles)
                lin = linearise_force_step(believed, settings=settings, plant=plant)
                run = run_force_step(believed, settings=settings, plant=plant, seed=0)
                t, tau = run.result.log.t, run.result.log.truth.tau_ext[:, j]
                pre = tau[(t > sc.t_step - 0.2) & (t < sc.t_step)].mean()
                post = tau[(t > sc.t_release - 0.5) & (t < sc.t_release)].mean()
                m = run.metrics
                print(
                    f"| {plant.config.name} ({plant.joint_names[j]}) | {scale:g} | {before} | "
                    f"{design.poles[0]:g} (p = {p:g}: {re:+.1f} rad/s, overshoot {os:.2f} %) | "
                    f"{100 * lin.step_response(j, 2.0)[-1]:.1f} % | {100 / scale:.1f} % | "
                    f"{m.overshoot:.2f} | {m.steady_state_error:.2f} | "
                    f"{100 * (post - pre) / sc.step:.1f} % |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
