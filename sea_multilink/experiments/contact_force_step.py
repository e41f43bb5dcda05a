"""Contact-force step (scenario ``force-step-contact``): a step of the normal force at a point on
a link pressing a plate, closed loop on the simulator.

The phases and the force joint j are those of the torque step (``force_step.py``); the
reference is a normal force f_d(t) [N] (preload, then preload + step at t_step), mapped to the
force joint's torque reference through the contact Jacobian along the plate's normal at the
planned contact pose, τ_d,j = -J_n,j f_d (``control/contact_force.py``); joint j's
resonance-ratio loop with compensation regulates its τ̂_ext,j to it, the other joints hold their
pose. Each tick the normal force is also estimated from every joint's τ̂_ext (DE) by least
squares, f̂ = -J_n τ̂_ext / ‖J_n‖², with ‖J_n‖ and the residual reported. The metrics
(:class:`StepMetrics`) are those of the torque step, on the TRUE normal force of the plate [N].

Multi-joint mode (``joints`` = ``"auto"``, ``"all"`` or joint names,
``contact_force.select_force_joints``): every force joint j ∈ S runs its resonance-ratio loop
with compensation on τ_d,S = -J_n,S f_d + N_Sᵀ K_post (q_post - q̂)_S
(``contact_force.ContactForceReference``: J_n at q̂ (default) or at the planned pose, the posture
q_post the planned press pose, K_post = K_env), the joints outside S hold their pose. Every j ∈ S is
designed on the same K_env: the plate's k ‖J_n,S‖² in series with the compliance the held
joints add at the contact point (``contact_force.multi_joint_K_env``). Then the S-block sees K_env I
(contact_force.py's docstring) and the force loop's gain is that of one joint designed on the
contact's stiffness: with each joint designed on its own k J_n,j² the loop gain would be |S|
times that (measured in docs/control.md). ``max_other_position_error`` is then over the held
joints, and :attr:`ContactForceStepRun.posture_error` the largest |N_S (q - q_post)_S| during
the force phase (true q).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sea_multilink.control.contact_force import (
    AUTO_RATIO,
    ContactForceReference,
    estimate_normal_force,
    multi_joint_K_env,
    normal_jacobian,
    select_force_joints,
)
from sea_multilink.control.force import ForceController, ForceControlSettings
from sea_multilink.errors import InputError
from sea_multilink.experiments.force_step import (
    UNSTABLE_OSCILLATION,
    ForceStepScenario,
    StepMetrics,
    build_force_step,
    commanded,
    force_step_estimator,
    force_step_scenario,
    noisier,
    sim_variant,
    step_metrics,
)
from sea_multilink.experiments.scenarios import contact_angle, home_pose
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import SimulationResult, Simulator

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ContactForcePlan:
    """The torque-step plan of the force joint and the force it stands for.

    Attributes: contact (index in the config); J_n (n,) [m] at the planned contact pose;
    torque_step, torque_preload: the torque-step arguments [N·m] (magnitudes);
    preload, step: the normal force's [N].
    """

    contact: int
    J_n: FloatArray
    joint: int
    torque_preload: float
    torque_step: float
    preload: float
    step: float

    def force_ref(self, t: FloatArray, sc: ForceStepScenario) -> FloatArray:
        """f_d [N] at times t: NaN outside force control."""
        f = np.where(t >= sc.t_step, self.preload + self.step, self.preload)
        active = (t >= sc.t_switch) & (t < sc.t_release)
        return np.where(active, f, np.nan)


def plan_contact_force(
    robot: SeaRobot, *, contact: int = 0, step: float | None = None, preload: float | None = None
) -> ContactForcePlan:
    """The plan of a normal-force step of ``step`` [N] from ``preload`` [N] (defaults: the
    forces whose torques on the force joint are the torque step's 5 N·m and 0.5 N·m)."""
    if not robot.contact_names:
        raise InputError(
            f"robot '{robot.config.name}' has no contacts: force-step-contact needs one"
        )
    q_home = home_pose(robot)
    j, q_touch = contact_angle(robot, contact, q_home)
    q_c = q_home.copy()
    q_c[j] = q_touch
    J_n = normal_jacobian(robot, q_c, contact)
    lever = abs(float(J_n[j]))
    if lever < 1e-6:
        raise InputError(f"contact {robot.contact_names[contact]}: joint {j} does not move it")
    f_step = 5.0 / lever if step is None else float(step)
    f_pre = 0.5 / lever if preload is None else float(preload)
    if not (np.isfinite(f_step) and f_step > 0 and np.isfinite(f_pre) and f_pre > 0):
        raise InputError(
            f"force-step-contact needs step > 0 and preload > 0 [N], got {step}, {preload}"
        )
    return ContactForcePlan(contact, J_n, j, lever * f_pre, lever * f_step, f_pre, f_step)


@dataclass(frozen=True)
class ContactForceSetup:
    """What a contact-force step runs: the plan, the torque-step scenario whose phases and
    position references it uses, the controller (on the believed robot), the simulated robot,
    the force joints S and, in the multi-joint mode, the reference of S (None: one joint)."""

    plan: ContactForcePlan
    scenario: ForceStepScenario
    controller: ForceController
    plant: SeaRobot
    joints: tuple[int, ...]
    reference: ContactForceReference | None


def build_contact_force_step(
    robot: SeaRobot,
    *,
    settings: ForceControlSettings | None = None,
    env_scale: float = 1.0,
    friction_scale: float = 1.0,
    step: float | None = None,
    preload: float | None = None,
    contact: int = 0,
    plant: SeaRobot | None = None,
    joints: str | Sequence[str] | None = None,
    joint_ratio: float = AUTO_RATIO,
    jacobian: str = "estimated",
) -> ContactForceSetup:
    """The contact-force step :func:`run_contact_force_step` simulates and
    ``loop_analysis.linearise_contact_force_step`` linearises. ``joints`` None: the force
    joint alone (the torque step's loop through J_n); else the multi-joint mode (module
    docstring) on ``select_force_joints(robot, J_n, joints, joint_ratio)``; ``jacobian``:
    where the multi-joint reference takes J_n (``"estimated"``: at q̂, or ``"planned"``)."""
    plan = plan_contact_force(robot, contact=contact, step=step, preload=preload)
    if joints is None:
        sc, controller, simulated = build_force_step(
            robot, settings=settings, env_scale=env_scale, friction_scale=friction_scale,
            step=plan.torque_step, preload=plan.torque_preload, contact=contact, plant=plant,
        )  # fmt: skip
        return ContactForceSetup(plan, sc, controller, simulated, (plan.joint,), None)
    S = select_force_joints(robot, plan.J_n, joints, joint_ratio, contact)
    sc = force_step_scenario(
        robot, contact=contact, step=plan.torque_step, preload=plan.torque_preload
    )
    K_env = sc.K_env.copy()
    K_env[list(S)] = multi_joint_K_env(robot, contact, plan.J_n, S)
    t_step, f0, f1 = sc.t_step, plan.preload, plan.preload + plan.step
    reference = ContactForceReference(
        robot, contact, S, lambda t: f1 if t >= t_step else f0, sc.q_press, K_env,
        plan.J_n, jacobian,
    )  # fmt: skip
    zero = np.zeros(robot.n)

    def force_mask(t: float) -> NDArray[np.bool_]:
        return reference.mask & (sc.t_switch <= t < sc.t_release)

    controller = ForceController(
        robot, sc.q_ref(), lambda t: zero, force_mask, K_env, force_step_estimator(robot),
        settings or ForceControlSettings(), pose_term=reference,
        env_projector=reference.environment_projector(),
    )  # fmt: skip
    simulated = sim_variant(plant or robot, env_scale=env_scale, friction_scale=friction_scale)
    return ContactForceSetup(plan, sc, controller, simulated, S, reference)


@dataclass(frozen=True)
class ContactForceStepRun:
    """A contact-force step: simulation, metrics on the true normal force [N], the estimate
    f̂ per tick [N] with ‖J_n‖ [m] and the residual per tick [N·m]."""

    result: SimulationResult
    metrics: StepMetrics
    scenario: ForceStepScenario
    plan: ContactForcePlan
    controller: ForceController
    f_hat: FloatArray
    residual: FloatArray
    info: dict[str, object] = field(default_factory=dict)
    joints: tuple[int, ...] = ()
    posture_error: float = 0.0

    @property
    def stable(self) -> bool:
        """No sustained oscillation of the true force (as ``force_step.simulated_stable``)."""
        return bool(self.metrics.oscillation <= UNSTABLE_OSCILLATION * self.plan.step)

    def estimate_error(self) -> float:
        """|mean(f̂) - mean(f)| over the last 0.5 s of the hold, % of the step."""
        sc, t = self.scenario, self.result.log.t
        last = (t >= sc.t_release - 0.5) & (t < sc.t_release)
        f = self.result.contact_force[last, self.plan.contact]
        return abs(float(self.f_hat[last].mean() - f.mean())) / self.plan.step * 100.0


def run_contact_force_step(
    robot: SeaRobot,
    *,
    settings: ForceControlSettings | None = None,
    env_scale: float = 1.0,
    friction_scale: float = 1.0,
    noise_scale: float = 1.0,
    step: float | None = None,
    preload: float | None = None,
    contact: int = 0,
    seed: int | None = None,
    plant: SeaRobot | None = None,
    joints: str | Sequence[str] | None = None,
    joint_ratio: float = AUTO_RATIO,
    jacobian: str = "estimated",
) -> ContactForceStepRun:
    """Plan (:func:`plan_contact_force`) and simulate a contact-force step
    (:func:`build_contact_force_step`: ``joints`` None, one force joint; else several)."""
    setup = build_contact_force_step(
        robot, settings=settings, env_scale=env_scale, friction_scale=friction_scale,
        step=step, preload=preload, contact=contact, plant=plant, joints=joints,
        joint_ratio=joint_ratio, jacobian=jacobian,
    )  # fmt: skip
    plan, sc, controller, plant = setup.plan, setup.scenario, setup.controller, setup.plant
    sign = -np.sign(plan.J_n[plan.joint])  # τ_ext,j = -J_n,j f
    if np.sign(sc.step) != sign:
        raise InputError("contact-force plan: the pressing side and the normal disagree")
    if noise_scale != 1.0:
        plant = noisier(plant, noise_scale)
    sim = Simulator(plant, seed=seed)
    sim.reset(q0=sc.q_start)
    f_hat: list[float] = []
    res: list[float] = []
    tau_d: list[FloatArray] = []

    def loop(meas: Measurement) -> FloatArray:
        tau = controller(meas)
        est = estimate_normal_force(plan.J_n, controller.estimator.out.tau_de)
        f_hat.append(est.force)
        res.append(est.residual)
        tau_d.append(np.where(controller.force_mask(meas.t), controller.tau_d, np.nan))
        return tau

    result = sim.run(loop, sc.duration)
    t = result.log.t
    log = dataclasses.replace(
        result.log,
        tau_d=commanded(sc, t) if setup.reference is None else np.array(tau_d),
        f_d=plan.force_ref(t, sc)[:, None],
        contact_names=(robot.contact_names[contact],),
    )
    result = dataclasses.replace(result, log=log)
    truth_f = result.contact_force[:, contact]
    metrics = step_metrics(result, sc, truth_f, plan.preload, plan.step)
    posture = 0.0
    if setup.reference is not None:
        metrics, posture = _multi_joint_metrics(result, sc, setup, truth_f, metrics)
    info: dict[str, object] = {
        "scenario": "force-step-contact",
        "contact": robot.contact_names[contact],
        "force_preload": plan.preload,
        "force_step": plan.step,
        "J_n": plan.J_n.tolist(),
        "J_n_norm": float(np.linalg.norm(plan.J_n)),
        "joint": robot.joint_names[sc.joint],
        "env_scale": env_scale,
        "friction_scale": friction_scale,
        "noise_scale": noise_scale,
        "poles": list(controller.settings.poles),
        "force_joints": [robot.joint_names[i] for i in setup.joints],
        "contact_jacobian": "planned" if setup.reference is None else jacobian,
        "posture_error": posture,
    }
    result.meta.update(info)
    return ContactForceStepRun(
        result, metrics, sc, plan, controller, np.array(f_hat), np.array(res), info,
        setup.joints, posture,
    )  # fmt: skip


def _multi_joint_metrics(
    result: SimulationResult,
    sc: ForceStepScenario,
    setup: ContactForceSetup,
    truth_f: FloatArray,
    metrics: StepMetrics,
) -> tuple[StepMetrics, float]:
    """The multi-joint mode's metrics: switch bump and HF torque the largest over S, the
    held joints' (outside S) largest |q - q_hold|, and the largest |N_S (q - q_post)_S| [rad]
    during the force phase (true q, N_S at the planned pose)."""
    assert setup.reference is not None and result.log.truth is not None
    plan, S = setup.plan, list(setup.joints)
    per = [
        step_metrics(result, dataclasses.replace(sc, joint=i), truth_f, plan.preload, plan.step)
        for i in S
    ]
    t, q = result.log.t, result.log.truth.q
    force = (t >= sc.t_switch) & (t < sc.t_release)
    held = np.ones(q.shape[1], bool)
    held[S] = False
    dq_held = np.abs(q[force][:, held] - sc.q_start[held])
    N = setup.reference.null_projector(sc.q_press)
    posture = float(np.abs((q[force][:, S] - sc.q_press[S]) @ N).max())
    metrics = dataclasses.replace(
        metrics,
        switch_jump=max(m.switch_jump for m in per),
        torque_noise=max(m.torque_noise for m in per),
        max_other_position_error=float(dq_held.max()) if dq_held.size else 0.0,
    )
    return metrics, posture


__all__ = [
    "ContactForcePlan",
    "ContactForceSetup",
    "ContactForceStepRun",
    "build_contact_force_step",
    "plan_contact_force",
    "run_contact_force_step",
]
