"""How much of a force step's miss on an arm `init` configured is the held joints' motor friction
(docs/control.md, "Soft environments").

    PYTHONPATH=. python scripts/held_friction.py

The Z1 (example-robot-data) and the iiwa14 (tests/data/arms/iiwa14.urdf), each configured by
`init` into a temporary directory, the torque step with rr+comp at the poles the design picks
(``loop_analysis.design_poles``, as `sea-multilink control` does), simulated three times: as
configured; with the Coulomb friction f_c of every position-held joint's motor set to 0; with
that of the force joint's motor set to 0 (the DOB cancels it there). Each row: overshoot,
steady-state error, residual oscillation of the true τ_ext (``force_step.StepMetrics``).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from sea_multilink.control.force import ForceControlSettings
from sea_multilink.experiments.force_step import force_step_scenario, run_force_step
from sea_multilink.experiments.loop_analysis import design_poles
from sea_multilink.robot import SeaRobot
from sea_multilink.scaffold import init_robot

ROBOTS = (
    ("z1", "example-robot-data:z1_description/urdf/z1.urdf"),
    (
        "iiwa14",
        str(Path(__file__).resolve().parent.parent / "tests" / "data" / "arms" / "iiwa14.urdf"),
    ),
)


def without_coulomb(robot: SeaRobot, held: bool) -> SeaRobot:
    """``robot`` with f_c = 0 on the position-held joints' motors (``held``) or on the force
    joint's."""
    j = force_step_scenario(robot).joint
    zeroed = (np.arange(robot.n) != j) == held
    return robot.with_joint_values(motor_coulomb=np.where(zeroed, 0.0, robot.f_c))


def main() -> None:
    print(
        "| robot (force joint, poles) | case | overshoot [%] | steady-state err [%] | "
        "residual osc. [N·m] |"
    )
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name, urdf in ROBOTS:
            robot = SeaRobot.from_yaml(init_robot(name, urdf, Path(tmp) / name).config)
            poles = design_poles(robot).poles
            assert poles is not None, f"{name}: the design finds no poles"
            settings = ForceControlSettings(poles=poles)
            label = f"{name} ({robot.joint_names[force_step_scenario(robot).joint]}, {poles[0]:g})"
            for case, plant in (
                ("as configured", robot),
                ("held joints' f_c = 0", without_coulomb(robot, held=True)),
                ("force joint's f_c = 0", without_coulomb(robot, held=False)),
            ):
                m = run_force_step(robot, settings=settings, plant=plant).metrics
                print(
                    f"| {label} | {case} | {m.overshoot:.2f} | {m.steady_state_error:.2f} | "
                    f"{m.oscillation:.4f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
