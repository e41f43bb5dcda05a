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
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sea_multilink.control.contact_force import estimate_normal_force, normal_jacobian
from sea_multilink.control.force import ForceController, ForceControlSettings
from sea_multilink.errors import InputError
from sea_multilink.experiments.force_step import (
    UNSTABLE_OSCILLATION,
    ForceStepScenario,
    StepMetrics,
    build_force_step,
    commanded,
    noisier,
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
) -> ContactForceStepRun:
    """Plan (:func:`plan_contact_force`) and simulate a contact-force step."""
    plan = plan_contact_force(robot, contact=contact, step=step, preload=preload)
    sc, controller, plant = build_force_step(
        robot, settings=settings, env_scale=env_scale, friction_scale=friction_scale,
        step=plan.torque_step, preload=plan.torque_preload, contact=contact, plant=plant,
    )  # fmt: skip
    sign = -np.sign(plan.J_n[plan.joint])  # τ_ext,j = -J_n,j f
    if np.sign(sc.step) != sign:
        raise InputError("contact-force plan: the pressing side and the normal disagree")
    if noise_scale != 1.0:
        plant = noisier(plant, noise_scale)
    sim = Simulator(plant, seed=seed)
    sim.reset(q0=sc.q_start)
    f_hat: list[float] = []
    res: list[float] = []

    def loop(meas: Measurement) -> FloatArray:
        tau = controller(meas)
        est = estimate_normal_force(plan.J_n, controller.estimator.out.tau_de)
        f_hat.append(est.force)
        res.append(est.residual)
        return tau

    result = sim.run(loop, sc.duration)
    t = result.log.t
    log = dataclasses.replace(
        result.log,
        tau_d=commanded(sc, t),
        f_d=plan.force_ref(t, sc)[:, None],
        contact_names=(robot.contact_names[contact],),
    )
    result = dataclasses.replace(result, log=log)
    truth_f = result.contact_force[:, contact]
    metrics = step_metrics(result, sc, truth_f, plan.preload, plan.step)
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
    }
    result.meta.update(info)
    return ContactForceStepRun(
        result, metrics, sc, plan, controller, np.array(f_hat), np.array(res), info
    )


__all__ = [
    "ContactForcePlan",
    "ContactForceStepRun",
    "plan_contact_force",
    "run_contact_force_step",
]
