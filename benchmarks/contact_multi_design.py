"""Why every force joint of the multi-joint contact-force mode is designed on one shared K_env
(docs/control.md, "Several force joints").

    PYTHONPATH=. python benchmarks/contact_multi_design.py [ROBOT] [JOINTS]

For ROBOT (default arm3) and the force joints JOINTS (default shoulder,elbow; as
``--contact-joints``) prints, for the design as built (every j ∈ S on K_env = k ‖J_n,S‖² in
series with the held joints, ``contact_force.multi_joint_K_env``) and for each joint designed on
its own plate stiffness k J_n,j² (the posture gain likewise): the design K_env of S, the
linearised loop's
dominant pole and the simulated step's metrics on the true plate force (one run each, the
default seed, the paper's poles); then the design as built without the compensation's plate model
projected on J_n (``ForceController.env_projector`` None: every joint its own plate).
"""

from __future__ import annotations

import sys

import numpy as np

from sea_multilink.experiments.contact_force_step import (
    ContactForceSetup,
    build_contact_force_step,
)
from sea_multilink.experiments.force_step import step_metrics
from sea_multilink.experiments.loop_analysis import (
    contact_main_joint,
    contact_operating_pose,
    linearise_loop,
)
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import Simulator


def own_stiffness(setup: ContactForceSetup) -> None:
    """Each force joint on its own k J_n,j² (design K_env and posture gain), in place."""
    assert setup.reference is not None
    S = list(setup.joints)
    k = setup.plant.config.contacts[setup.plan.contact].stiffness
    own = k * setup.plan.J_n[S] ** 2
    setup.controller.K_env[S] = own  # the gains follow at the next tick (online inertia)
    setup.reference.K_posture[S] = own


def report(label: str, setup: ContactForceSetup) -> None:
    S = list(setup.joints)
    plan, sc = setup.plan, setup.scenario
    j = contact_main_joint(setup)
    direction = np.zeros(setup.plant.n)
    direction[S] = plan.J_n[S] / plan.J_n[j]
    t_op = 0.5 * (sc.t_step + sc.t_release)
    q0 = contact_operating_pose(setup)
    lin = linearise_loop(setup.controller, setup.plant, q0, t_op, reference=direction)
    sim = Simulator(setup.plant)
    sim.reset(q0=sc.q_start)
    result = sim.run(setup.controller, sc.duration)
    m = step_metrics(result, sc, result.contact_force[:, plan.contact], plan.preload, plan.step)
    peak = float(np.abs(result.tau_m_applied[:, S]).max())
    print(
        f"{label}: K_env of S {np.round(setup.controller.K_env[S], 1).tolist()} N·m/rad; "
        f"linearised dominant pole {lin.dominant_pole.real:+.1f} {lin.dominant_pole.imag:+.1f}j "
        f"rad/s ({'stable' if lin.stable else 'UNSTABLE'}); simulated overshoot "
        f"{m.overshoot:.2f} %, settling {m.settling_time:.3f} s, steady-state error "
        f"{m.steady_state_error:.2f} %, residual oscillation {m.oscillation:.4f} N, largest "
        f"|τ_m| of S {peak:.1f} N·m"
    )


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "arm3"
    joints = sys.argv[2] if len(sys.argv) > 2 else "shoulder,elbow"
    robot = SeaRobot.from_yaml(name)
    report("shared K_env (as built)", build_contact_force_step(robot, joints=joints))
    setup = build_contact_force_step(robot, joints=joints)
    own_stiffness(setup)
    report("each joint on its own k J_n,j²", setup)
    setup = build_contact_force_step(robot, joints=joints)
    setup.controller.env_projector = None
    report("without the plate model's projection on J_n", setup)


if __name__ == "__main__":
    main()
