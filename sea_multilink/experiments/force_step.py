"""Force step on a plate (section 6.3 of the paper, Figure 18), closed loop on the simulator.

Phases (the force joint j is the one that best moves the contact along its plate's normal;
every other joint holds its home pose in position control throughout):

1. ``approach`` [0, t_touch]: motor-side position PD (Tomei) from a standoff to a light press
   whose external torque is about ``preload`` [N·m];
2. ``force`` [t_switch, t_release): bump-free switch of joint j to force control with
   τ_d = preload, then the step τ_d = preload + ``step`` at t_step;
3. ``retreat`` [t_release, end]: bump-free switch back to position control, back to the
   standoff.

Everything uses the simulated sensors (quantised encoders, noisy accelerometers) through the
controller; the metrics (:func:`step_metrics`) are computed on the TRUE τ_ext of the log.
The simulated robot may differ from the nominal one the controller is built on
(:func:`sim_variant`: environment stiffness, motor friction).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sea_multilink.control.force import ForceController, ForceControlSettings, joint_env_stiffness
from sea_multilink.control.position import DEFAULT_KP_OVER_K
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import EstimatorSettings, OnlineEstimator
from sea_multilink.experiments.scenarios import contact_angle
from sea_multilink.motion.scenario import home_pose
from sea_multilink.motion.trajectory import MinJerkPath
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import SimulationResult, Simulator

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SeenEnvironment:
    """The environment a force joint j sees at the contact pose: the plate in series with the
    compliance that the position-held joints add at the contact point, each held joint a
    spring K_i in series with its position loop's K_p = DEFAULT_KP_OVER_K K_i (k_held,i):
    1/K_env = (1/k_j)(1 + Σ_{i≠j} k_i/k_held,i), k_i = the plate's K_env of joint i alone
    (``joint_env_stiffness``).

    Attributes:
        joint: j. K_env: the stiffness j sees [N·m/rad]. plate_share: the plate's part of
        1/K_env [-]. held_shares: each held joint's part (n,) (0 at j); the shares sum to 1.
    """

    joint: int
    K_env: float
    plate_share: float
    held_shares: FloatArray

    def describe(self, robot: SeaRobot, most: int = 2) -> str:
        """One line: K/K_env and where the compliance is (the ``most`` largest held shares)."""
        j = self.joint
        order = [int(i) for i in np.argsort(-self.held_shares)[:most] if self.held_shares[i] > 0]
        held = ", ".join(
            f"{robot.joint_names[i]} (K = {robot.K[i]:.4g} N·m/rad) "
            f"{100 * self.held_shares[i]:.0f} %"
            for i in order
        )
        return (
            f"{robot.joint_names[j]} presses an environment of K_env = {self.K_env:.4g} N·m/rad "
            f"through its spring of K = {robot.K[j]:.4g} N·m/rad (K/K_env = "
            f"{robot.K[j] / self.K_env:.3g}); of the environment's compliance the plate is "
            f"{100 * self.plate_share:.0f} %"
            + (f", the held joints' springs {held}" if held else "")
        )


@dataclass(frozen=True)
class ForceStepScenario:
    """The planned force step (times [s], angles [rad], torques [N·m])."""

    joint: int
    q_start: FloatArray
    q_press: FloatArray
    K_env: FloatArray  # design environment stiffness per joint [N·m/rad] (n,)
    preload: float
    step: float
    seen: SeenEnvironment  # what the force joint presses, at the touch pose
    t_touch: float = 1.0
    t_switch: float = 1.2
    t_step: float = 1.5
    t_release: float = 3.5
    duration: float = 4.2

    def q_ref(self) -> MinJerkPath:
        """Position reference: standoff, press, hold, back to the standoff."""
        t = [0.0, 0.2, self.t_touch, self.t_release + 0.1, self.duration - 0.1]
        Q = [self.q_start, self.q_start, self.q_press, self.q_press, self.q_start]
        return MinJerkPath(np.array(t), np.array(Q))

    def tau_ref(self, t: float) -> FloatArray:
        """τ_d(t) [N·m]: preload, then preload + step from t_step, on the force joint."""
        out = np.zeros(self.q_start.size)
        out[self.joint] = self.preload + (self.step if t >= self.t_step else 0.0)
        return out

    def force_mask(self, t: float) -> NDArray[np.bool_]:
        m = np.zeros(self.q_start.size, dtype=bool)
        m[self.joint] = self.t_switch <= t < self.t_release
        return m


def seen_environment(robot: SeaRobot, joint: int, k_env: FloatArray) -> SeenEnvironment:
    """:class:`SeenEnvironment` of ``joint`` from the plate's per-joint stiffness ``k_env``
    [N·m/rad] (n,) (``joint_env_stiffness`` at the contact pose)."""
    k_held = 1.0 / (1.0 / (DEFAULT_KP_OVER_K * robot.K) + 1.0 / robot.K)
    terms = np.where(np.arange(robot.n) != joint, k_env / k_held, 0.0)
    total = 1.0 + float(np.sum(terms))
    return SeenEnvironment(joint, float(k_env[joint]) / total, 1.0 / total, terms / total)


def force_step_scenario(
    robot: SeaRobot,
    *,
    contact: int = 0,
    step: float = 5.0,
    preload: float = 0.5,
    standoff: float = 0.1,
) -> ForceStepScenario:
    """Plan a force step of ``step`` [N·m] on ``contact`` (index in the config)."""
    if not robot.contact_names:
        raise InputError(f"robot '{robot.config.name}' has no contacts: force-step needs one")
    if not (np.isfinite(step) and step != 0 and np.isfinite(preload) and preload > 0):
        raise InputError(f"force step needs step != 0 and preload > 0 [N·m], got {step}, {preload}")
    q_home = home_pose(robot)
    j, q_touch = contact_angle(robot, contact, q_home)
    limit = float(robot.torque_limit[j])
    if abs(preload) + abs(step) > limit:  # refused before anything is simulated
        name = robot.joint_names[j]
        raise InputError(
            f"a force step of {step:g} N·m from a preload of {preload:g} N·m on '{name}' needs "
            f"{abs(preload) + abs(step):g} N·m of contact torque, beyond the joint's torque_limit "
            f"{limit:g} N·m (config joints[{robot.config.joints.index(robot.config.joint(name))}]"
            f".torque_limit); give |step| + preload at most {limit:g} N·m"
        )
    side = 1.0 if q_touch > q_home[j] else -1.0
    q_c = q_home.copy()
    q_c[j] = q_touch
    k_env = joint_env_stiffness(robot, contact, q_c)
    seen = seen_environment(robot, j, k_env)
    K = robot.K[j]
    k_series = 1.0 / (1.0 / (DEFAULT_KP_OVER_K * K) + 1.0 / K + 1.0 / k_env[j])
    q_start, q_press = q_home.copy(), q_home.copy()
    q_start[j] = q_touch - side * standoff
    # the position loop stops within its Coulomb deadband f_c / K_p short of its target
    deadband = robot.f_c[j] / (DEFAULT_KP_OVER_K * K)
    q_press[j] = q_touch + side * (preload / k_series + deadband)
    K_env = np.where(k_env > 1e-9, k_env, seen.K_env)
    K_env[j] = seen.K_env
    sign = side  # pressing in +q gives τ_ext > 0 (Eq. 1)
    return ForceStepScenario(j, q_start, q_press, K_env, sign * preload, sign * step, seen)


def sim_variant(
    robot: SeaRobot, *, env_scale: float = 1.0, friction_scale: float = 1.0
) -> SeaRobot:
    """The robot to simulate: the plates' stiffness times ``env_scale``, the motor friction
    (f_v, f_c) times ``friction_scale``; the nominal ``robot`` is left unchanged."""
    if not (env_scale > 0 and friction_scale >= 0):
        raise InputError(
            f"env_scale must be > 0 and friction_scale >= 0, got {env_scale}, {friction_scale}"
        )
    cfg = robot.config
    joints = [
        j.model_copy(
            update={
                "motor_viscous": j.motor_viscous * friction_scale,
                "motor_coulomb": j.motor_coulomb * friction_scale,
            }
        )
        for j in cfg.joints
    ]
    contacts = [c.model_copy(update={"stiffness": c.stiffness * env_scale}) for c in cfg.contacts]
    return SeaRobot(cfg.model_copy(update={"joints": joints, "contacts": contacts}))


@dataclass(frozen=True)
class StepMetrics:
    """Step response of the true τ_ext on the force joint.

    Attributes:
        overshoot: peak beyond the target, % of the step (0 if none).
        settling_time: time after the step until |τ - target| stays within 2 % of the step [s].
        steady_state_error: |mean(τ) - target| over the last 0.5 s of the force phase, % of step.
        oscillation: half peak-to-peak of τ about its mean over that window [N·m].
        max_other_position_error: largest |q - q_hold| of the position-held joints during the
            force phase [rad] (0 for one joint).
        switch_jump: largest |mean τ_m over the 5 ticks after a switch - mean over the 5
            before| at the two switches [N·m] (motor torque, joint j).
        torque_noise: RMS of τ_m minus its 20 ms moving average over the steady window [N·m].
    """

    overshoot: float
    settling_time: float
    steady_state_error: float
    oscillation: float
    max_other_position_error: float
    switch_jump: float
    torque_noise: float

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


def step_metrics(
    result: SimulationResult,
    sc: ForceStepScenario,
    signal: FloatArray | None = None,
    preload: float | None = None,
    step_size: float | None = None,
) -> StepMetrics:
    """Metrics (:class:`StepMetrics`) of a force-step run, on the log's truth: the true τ_ext
    of the force joint against sc's preload and step, or ``signal`` (N,) against ``preload``
    and ``step_size`` (the contact-force step: the true normal force [N])."""
    log = result.log
    if log.truth is None:
        raise InputError("step metrics need a simulated log (truth columns)")
    t = log.t
    if signal is None:
        tau, target, step_signed = log.truth.tau_ext[:, sc.joint], sc.preload + sc.step, sc.step
    else:
        if preload is None or step_size is None:
            raise InputError("step_metrics: give preload and step_size with signal")
        tau, target, step_signed = np.asarray(signal, float), preload + step_size, step_size
    step = abs(step_signed)
    win = (t >= sc.t_step) & (t < sc.t_release)
    tw, e = t[win] - sc.t_step, (tau[win] - target) * np.sign(step_signed)
    overshoot = max(0.0, float(e.max()) / step * 100.0)
    outside = np.nonzero(np.abs(e) > 0.02 * step)[0]
    settling = (
        float(tw[outside[-1] + 1])
        if outside.size and outside[-1] + 1 < tw.size
        else (0.0 if not outside.size else float("inf"))
    )
    last = (t >= sc.t_release - 0.5) & (t < sc.t_release)
    sse = abs(float(tau[last].mean()) - target) / step * 100.0
    osc = 0.5 * float(tau[last].max() - tau[last].min())
    others = np.arange(tau.size and log.truth.q.shape[1]) != sc.joint
    force = (t >= sc.t_switch) & (t < sc.t_release)
    q_err = np.abs(log.truth.q[force][:, others] - sc.q_start[others])
    tau_m = result.tau_m_applied[:, sc.joint]
    jumps = []
    for ts in (sc.t_switch, sc.t_release):
        k = int(np.searchsorted(t, ts))
        jumps.append(abs(tau_m[k : k + 5].mean() - tau_m[k - 5 : k].mean()))
    kernel = np.ones(10) / 10.0
    hf = tau_m[last] - np.convolve(tau_m[last], kernel, mode="same")
    return StepMetrics(
        overshoot,
        settling,
        sse,
        osc,
        float(q_err.max()) if q_err.size else 0.0,
        float(max(jumps)),
        float(np.sqrt(np.mean(hf[5:-5] ** 2))),
    )


@dataclass(frozen=True)
class HeldDeflection:
    """How far a position-held joint moved under the force step's load, and the statics that
    explain it: held by the motor PD (stiffness K_p on θ) in series with the spring K, a change
    Δτ_sp of the spring torque moves the link by Δq = -Δτ_sp (1/K_p + 1/K), less what the
    motor's Coulomb friction holds: before and after, each anywhere in ±f_c, so at most
    2 f_c / K_p either way."""

    joint: int
    moved: float  # Δq [rad], the last 0.5 s of the step against the first 0.1 s of the run
    spring_torque_change: float  # Δτ_sp = Δ(K (θ - q)) [N·m]
    predicted: float  # -Δτ_sp (1/K_p + 1/K) [rad]
    friction_band: float  # 2 f_c / K_p [rad]: the prediction's uncertainty from motor friction
    kp: float  # the held joint's motor PD gain [N·m/rad]


def held_deflections(run: ForceStepRun, plant: SeaRobot) -> list[HeldDeflection]:
    """Per position-held joint, largest |Δq| first: what the step's load did to the hold
    (:class:`HeldDeflection`), on the simulated truth of ``plant`` (its K)."""
    log, sc = run.result.log, run.scenario
    if log.truth is None:
        raise InputError("held deflections need a simulated log (truth columns)")
    t, q, theta = log.t, log.truth.q, log.truth.theta
    K, kp = plant.K, run.controller.position.kp
    before = t < min(0.1, sc.t_touch)
    last = (t >= sc.t_release - 0.5) & (t < sc.t_release)
    out = []
    for i in range(q.shape[1]):
        if i == sc.joint:
            continue
        moved = float(q[last, i].mean() - q[before, i].mean())
        sp = K[i] * (theta[:, i] - q[:, i])
        d_sp = float(sp[last].mean() - sp[before].mean())
        predicted = -d_sp * (1 / kp[i] + 1 / K[i])
        band = 2 * float(plant.f_c[i]) / float(kp[i])
        out.append(HeldDeflection(i, moved, d_sp, predicted, band, float(kp[i])))
    return sorted(out, key=lambda h: -abs(h.moved))


@dataclass(frozen=True)
class ForceStepRun:
    """A force-step run: the simulation, its metrics and what produced them."""

    result: SimulationResult
    metrics: StepMetrics
    scenario: ForceStepScenario
    controller: ForceController
    info: dict[str, object] = field(default_factory=dict)


def force_step_estimator(robot: SeaRobot, *, live: bool = False) -> OnlineEstimator:
    """The online estimator the force-step controller reads: the per-joint filter bank
    whatever the config's ``estimation.filter``: the force loop's design, its tables in
    docs/control.md and its simulated robustness grids are measured with it. (The arm filter
    gives the same linearised loop on arm3, dominant mode at -12.9 rad/s:
    tests/test_loop_analysis.py; the "marginal pole" noted before was the linearisation
    holding the unused bank's state while the arm filter ran.) ``live``: the live-data input
    rules on (a stuck accelerometer, the encoders' glitch rules: inputs/gating.py), as on a
    rig; off for the simulated steps and the loop analysis."""
    settings = EstimatorSettings.from_config(robot, filter="joint")
    return OnlineEstimator(robot, settings, live_sensors=live)


def force_step_controller(
    robot: SeaRobot,
    sc: ForceStepScenario,
    settings: ForceControlSettings | None = None,
    estimator: OnlineEstimator | None = None,
) -> ForceController:
    """The force-step controller, on the simulator and on a rig: position control to the
    press, bump-free switch to force control on the force joint, the step, back. It steps
    ``estimator`` once per call (default: its own :func:`force_step_estimator` on
    ``robot``; a rig runner gives it the one it records, so that one filter runs per tick).
    """
    estimator = estimator if estimator is not None else force_step_estimator(robot)
    return ForceController(
        robot, sc.q_ref(), sc.tau_ref, sc.force_mask, sc.K_env, estimator,
        settings or ForceControlSettings(),
    )  # fmt: skip


def build_force_step(
    robot: SeaRobot,
    *,
    settings: ForceControlSettings | None = None,
    env_scale: float = 1.0,
    friction_scale: float = 1.0,
    step: float = 5.0,
    preload: float = 0.5,
    contact: int = 0,
    plant: SeaRobot | None = None,
) -> tuple[ForceStepScenario, ForceController, SeaRobot]:
    """(scenario, controller on ``robot`` (the robot as believed: calibrated) with its own
    online estimator, simulated robot = :func:`sim_variant` of ``plant``, default ``robot``):
    what :func:`run_force_step` simulates and ``loop_analysis.linearise_force_step``
    linearises."""
    sc = force_step_scenario(robot, contact=contact, step=step, preload=preload)
    controller = force_step_controller(robot, sc, settings)
    simulated = sim_variant(plant or robot, env_scale=env_scale, friction_scale=friction_scale)
    return sc, controller, simulated


def run_force_step(
    robot: SeaRobot,
    *,
    settings: ForceControlSettings | None = None,
    env_scale: float = 1.0,
    friction_scale: float = 1.0,
    step: float = 5.0,
    preload: float = 0.5,
    contact: int = 0,
    seed: int | None = None,
    noise_scale: float = 1.0,
    plant: SeaRobot | None = None,
) -> ForceStepRun:
    """Plan and simulate a force step with the controller built on the nominal ``robot``;
    the simulated robot is :func:`sim_variant` of it, its sensor noise (accelerometers,
    torque sensor, motor torque) times ``noise_scale``."""
    sc, controller, simulated = build_force_step(
        robot, settings=settings, env_scale=env_scale, friction_scale=friction_scale,
        step=step, preload=preload, contact=contact, plant=plant,
    )  # fmt: skip
    if noise_scale != 1.0:
        simulated = noisier(simulated, noise_scale)
    sim = Simulator(simulated, seed=seed)
    sim.reset(q0=sc.q_start)
    result = sim.run(controller, sc.duration)
    result = dataclasses.replace(
        result, log=dataclasses.replace(result.log, tau_d=commanded(sc, result.log.t))
    )
    s = controller.settings
    info: dict[str, object] = {
        "scenario": "force-step",
        "controller": s.kind,
        "dob": s.dob,
        "poles": list(s.poles),
        "J_link_scale": s.J_link_scale,
        "env_scale": env_scale,
        "friction_scale": friction_scale,
        "noise_scale": noise_scale,
        "joint": robot.joint_names[sc.joint],
        "K_env_design": float(sc.K_env[sc.joint]),
        "preload": sc.preload,
        "step": sc.step,
        "t_switch": sc.t_switch,
        "t_step": sc.t_step,
        "t_release": sc.t_release,
    }
    result.meta.update(info)
    return ForceStepRun(result, step_metrics(result, sc), sc, controller, info)


#: The force step with rr+comp passes at these bounds (the paper's rig: section 6.3); the
#: main job and ``control`` both hold every robot to them.
RR_COMP_MAX_OVERSHOOT = 2.0  # [%]
RR_COMP_MAX_STEADY_STATE_ERROR = 1.0  # [%]

#: A simulated step counts as unstable when its residual oscillation (half peak-to-peak over
#: the last 0.5 s of the hold) exceeds this fraction of the step: a growing or limit-cycling
#: loop; friction's stick-slip on a stable loop stays below it (the rig's plain PD: 3.8 %).
UNSTABLE_OSCILLATION = 0.05


def simulated_stable(run: ForceStepRun) -> bool:
    """Whether the simulated step ended without a sustained oscillation
    (:data:`UNSTABLE_OSCILLATION`)."""
    return bool(run.metrics.oscillation <= UNSTABLE_OSCILLATION * abs(run.scenario.step))


def commanded(sc: ForceStepScenario, t: FloatArray) -> FloatArray:
    """τ_d [N·m] (N, n) at the ticks t: the reference where a joint is under force control,
    NaN elsewhere (the log's ``tau_d.<joint>`` columns)."""
    out = np.full((t.size, sc.q_start.size), np.nan)
    for k, tk in enumerate(t):
        mask = sc.force_mask(float(tk))
        out[k, mask] = sc.tau_ref(float(tk))[mask]
    return out


def noisier(robot: SeaRobot, scale: float) -> SeaRobot:
    """``robot`` with its accelerometers', torque sensors' and motor torque noise × ``scale``."""
    if not (np.isfinite(scale) and scale >= 0):
        raise InputError(f"noise scale must be finite and >= 0, got {scale}")
    cfg = robot.config
    accs = [a.model_copy(update={"noise": a.noise * scale}) for a in cfg.accelerometers]
    joints = []
    for j in cfg.joints:
        upd: dict[str, object] = {"motor_torque_noise": j.motor_torque_noise * scale}
        if j.torque_sensor is not None:
            upd["torque_sensor"] = j.torque_sensor.model_copy(
                update={"noise": j.torque_sensor.noise * scale}
            )
        joints.append(j.model_copy(update=upd))
    return SeaRobot(cfg.model_copy(update={"joints": joints, "accelerometers": accs}))


def compare_controllers(
    robot: SeaRobot,
    kinds: tuple[str, ...] = ("pd", "rr", "rr+comp"),
    **kw: Any,
) -> dict[str, ForceStepRun]:
    """The same force step under several controllers (Figure 18). ``kw``: the
    :class:`ForceControlSettings` fields (poles, dob, J_link_scale, ...) and run_force_step's
    keywords (env_scale, friction_scale, step, preload, seed)."""
    setting_keys = {f.name for f in dataclasses.fields(ForceControlSettings)}
    settings_kw = {k: v for k, v in kw.items() if k in setting_keys}
    run_kw = {k: v for k, v in kw.items() if k not in setting_keys}
    return {
        kind: run_force_step(
            robot, settings=ForceControlSettings(kind=kind, **settings_kw), **run_kw
        )
        for kind in kinds
    }


def force_step_series(
    runs: dict[str, ForceStepRun],
) -> tuple[FloatArray, dict[str, FloatArray], FloatArray, str]:
    """(t, {controller: true τ_ext of the force joint}, reference (NaN outside force
    control), joint name) of runs made by :func:`compare_controllers`."""
    any_run = next(iter(runs.values()))
    sc, log = any_run.scenario, any_run.result.log
    t = log.t
    out = {}
    for kind, run in runs.items():
        truth = run.result.log.truth
        assert truth is not None
        out[kind] = truth.tau_ext[:, sc.joint]
    ref = np.array([sc.tau_ref(x)[sc.joint] for x in t])
    active = (t >= sc.t_switch) & (t < sc.t_release)
    joint = str(any_run.info.get("joint", sc.joint))
    return t, out, np.where(active, ref, np.nan), joint
