"""Elastic-joint (Spong) simulator of an SEA robot with its sensors and contacts.

Link side (Eq. 1 generalised, Pinocchio ABA):
    M(q) q̈ + C(q, q̇) q̇ + g(q) + C_link q̇ + τ_ext = K (θ - q)
Motor side (Eq. 2, 5), per joint, at the link side of the gear:
    J_m θ̈ + f_v θ̇ + f_c sign(θ̇) = τ_m - K (θ - q)

Integration: semi-implicit (symplectic) Euler at ``substeps`` steps per control period Ts:
velocities first from the forces at the current positions, then positions with the new
velocities. It needs one ABA per step, has bounded (non-drifting) energy error of order
ω·dt for an oscillation of frequency ω, and lets Coulomb friction be treated implicitly:
the motor velocity update solves J_m (θ̇⁺ - θ̇) = dt (τ_m - τ_sp - f_v θ̇⁺) - dt f_c σ with
σ ∈ sign(θ̇⁺) set-valued, whose solution is a soft-threshold of the friction-free velocity.
The motor therefore sticks exactly at zero speed (stiction up to f_c) and never chatters.

The controller is called once per tick with that tick's :class:`Measurement` and its output
is held (zero-order hold) over the tick; the command is clipped to ±torque_limit.

Per tick k the log row holds the state at t_k, the sensor outputs at t_k, and the motor
torque applied over [t_k, t_k + Ts).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from sea_multilink.errors import InputError, SimulationError
from sea_multilink.log import SeaLog, TrueState
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry, TreeAccelModel
from sea_multilink.sensors.gyro_model import GyroGeometry, TreeGyroModel
from sea_multilink.sim import kernels
from sea_multilink.sim.environment import SpringPlates
from sea_multilink.sim.sensors import SampledChannel

FloatArray = NDArray[np.float64]


Controller = Callable[[Measurement], FloatArray]
"""A controller maps the tick's measurement to the motor torque command [N·m], shape (n,)."""


@dataclass(frozen=True)
class SimulationResult:
    """A simulated run: the log (with ground truth) and what only a simulator knows."""

    log: SeaLog
    contact_force: FloatArray  # (N, n_contacts) plate normal force [N]
    tau_m_applied: FloatArray  # (N, n) torque applied after saturation [N·m]
    dtheta: FloatArray  # (N, n) true motor velocity [rad/s]
    meta: dict[str, object] = field(default_factory=dict)


#: A true link angle this far [rad] outside its URDF limits counts as having left them (a
#: spring's deflection at a limit the plan reaches stays below it).
LIMIT_TOLERANCE = 1e-3


def limit_excursions(robot: SeaRobot, t: FloatArray, q: FloatArray) -> list[dict[str, object]]:
    """The joints whose true link angle ``q`` [rad] (N, n) left their URDF limits during the
    run (ticks ``t`` [s]): per joint, its name, the limits [rad], when it first left them
    [s], how far it went at most [rad] beyond the limit it crossed and when, and the time it
    spent outside [s]. The simulator does not enforce the limits (no joint stops): a run
    whose joint left them is not a run the real robot can make."""
    out: list[dict[str, object]] = []
    Ts = float(t[1] - t[0]) if t.size > 1 else float(robot.config.Ts)
    for j, name in enumerate(robot.joint_names):
        lo, hi = float(robot.q_lower[j]), float(robot.q_upper[j])
        beyond = np.maximum(lo - q[:, j], q[:, j] - hi)  # > 0 outside
        if not np.any(beyond > LIMIT_TOLERANCE):
            continue
        k_first = int(np.argmax(beyond > LIMIT_TOLERANCE))
        k_worst = int(np.argmax(beyond))
        out.append(
            {
                "joint": name,
                "lower": lo,
                "upper": hi,
                "first_t": float(t[k_first]),
                "beyond": float(beyond[k_worst]),
                "worst_t": float(t[k_worst]),
                "worst_q": float(q[k_worst, j]),
                "outside_s": float(np.count_nonzero(beyond > LIMIT_TOLERANCE) * Ts),
            }
        )
    return out


def describe_excursions(excursions: list[dict[str, object]]) -> str:
    """One line per joint of :func:`limit_excursions`, for the console."""
    return "\n".join(
        f"JOINT LIMIT: {e['joint']} left its URDF limits [{e['lower']:.4g}, {e['upper']:.4g}] "
        f"rad at t = {e['first_t']:.3f} s and went {e['beyond']:.4g} rad beyond them (q = "
        f"{e['worst_q']:.4g} rad at t = {e['worst_t']:.3f} s; {e['outside_s']:.3f} s outside)"
        for e in excursions
    )


def zero_torque(meas: Measurement) -> FloatArray:
    """A controller that commands no torque."""
    return np.zeros_like(meas.q)


class Simulator:
    """Simulate a :class:`SeaRobot` with its configured sensors and (optionally) contacts.

    Args:
        robot: the robot; its config gives Ts, substeps, sensors and contacts.
        substeps: integration steps per Ts (default: ``config.sim.substeps``, >= 2).
        seed: seed of the sensor noise (default: ``config.sim.seed``).
        contacts: False to take the plates away (identification and calibration runs).
    """

    def __init__(
        self,
        robot: SeaRobot,
        *,
        substeps: int | None = None,
        seed: int | None = None,
        contacts: bool = True,
    ):
        cfg = robot.config
        self.robot = robot
        self._data = robot.new_data()
        self.Ts = cfg.Ts
        self.substeps = cfg.sim.substeps if substeps is None else int(substeps)
        if self.substeps < 1:
            raise InputError(f"substeps must be >= 1, got {self.substeps}")
        self.dt = self.Ts / self.substeps
        self.seed = cfg.sim.seed if seed is None else seed
        self.plates = SpringPlates(robot) if contacts else None
        n = robot.n
        self.q = np.zeros(n)
        self.dq = np.zeros(n)
        self.theta = np.zeros(n)
        self.dtheta = np.zeros(n)
        self._tau_env = np.zeros(n)
        self._tau_sp = np.zeros(n)
        self._tau = np.zeros(n)
        self._ddq = np.zeros(n)
        self._dq_k = np.zeros(n)  # the link's velocity at the tick's time (measure)
        self._step_coefficients()
        self._build_sensors()

    def _build_sensors(self) -> None:
        rng = np.random.default_rng(self.seed)
        robot, cfg = self.robot, self.robot.config
        accs = cfg.accelerometers

        def rep(values: list[float]) -> FloatArray:
            return np.repeat(np.asarray(values, float), 3)

        self._acc = SampledChannel(
            3 * len(accs),
            self.Ts,
            rate=rep([a.rate for a in accs]),
            noise=rep([a.noise for a in accs]),
            resolution=rep([a.resolution for a in accs]),
            range_=rep([a.range for a in accs]),
            latency=rep([a.latency for a in accs]),
            bandwidth=rep([a.bandwidth for a in accs]),
            rng=np.random.default_rng(rng.integers(2**63)),
            filter_order=np.repeat(np.array([a.filter_order for a in accs], np.int64), 3),
        )
        # the one accelerometer model (the estimators' and calibration's), bias included
        self._acc_model = TreeAccelModel(robot, SensorGeometry.on_bodies(robot))
        self._x = np.zeros((robot.n, 3))  # (q, q̇, q̈) of every joint, the model's input
        sensors = [cfg.joint(name).torque_sensor for name in robot.joint_names]
        self._ref_joints = np.array([s is not None for s in sensors])
        ts = [s for s in sensors if s is not None]
        self._ref = SampledChannel(
            len(ts),
            self.Ts,
            rate=np.array([s.rate for s in ts]),
            noise=np.array([s.noise for s in ts]),
            resolution=np.array([s.resolution for s in ts]),
            range_=np.array([s.range for s in ts]),
            latency=np.array([s.latency for s in ts]),
            bandwidth=None,
            rng=np.random.default_rng(rng.integers(2**63)),
        )
        self._torque_rng = np.random.default_rng(rng.integers(2**63))
        # gyroscopes: a generator of their own, drawn last, so that a config without gyros
        # simulates bit-identically to before they existed
        gyros = [a.gyro for a in accs if a.gyro is not None]
        self._gyro_model = TreeGyroModel(robot, GyroGeometry.from_robot(robot))
        self._gyro = SampledChannel(
            3 * len(gyros),
            self.Ts,
            rate=rep([g.rate for g in gyros]),  # type: ignore[misc]
            noise=rep([g.noise for g in gyros]),
            resolution=rep([g.resolution for g in gyros]),
            range_=rep([g.range for g in gyros]),
            latency=rep([g.latency for g in gyros]),  # type: ignore[misc]
            bandwidth=rep([g.bandwidth for g in gyros]),  # type: ignore[misc]
            rng=np.random.default_rng(rng.integers(2**63)),
            filter_order=np.repeat(np.array([g.filter_order for g in gyros], np.int64), 3),
        )
        self._gyro_out = np.empty(3 * len(gyros))
        self._acc_out = np.empty(3 * len(accs))
        self._ref_out = np.empty(len(ts))

    # ----------------------------------------------------------------- state
    def reset(
        self,
        q0: ArrayLike | None = None,
        dq0: ArrayLike | None = None,
        theta0: ArrayLike | None = None,
        dtheta0: ArrayLike | None = None,
    ) -> None:
        """Set the initial state [rad, rad/s] and restart the sensors.

        By default q0 = 0 and everything is at rest, with θ0 in static equilibrium:
        K (θ0 - q0) = g(q0) + τ_ext(q0), τ_ext from the plates at q0."""
        robot = self.robot
        self.q = robot.joint_vector(np.zeros(robot.n) if q0 is None else q0, "q0").copy()
        self.dq = robot.joint_vector(np.zeros(robot.n) if dq0 is None else dq0, "dq0").copy()
        if theta0 is None:
            tau_env = np.zeros(robot.n)
            if self.plates is not None:
                self.plates.generalized_force(self.q, np.zeros(robot.n), tau_env)
            g = pin.computeGeneralizedGravity(robot.model, self._data, self.q)
            self.theta = self.q + (g - tau_env) / robot.K
        else:
            self.theta = robot.joint_vector(theta0, "theta0").copy()
        self.dtheta = robot.joint_vector(
            np.zeros(robot.n) if dtheta0 is None else dtheta0, "dtheta0"
        )
        self.dtheta = self.dtheta.copy()
        self._acc.reset()
        self._gyro.reset()
        self._ref.reset()

    def _link_acceleration(self) -> FloatArray:
        """q̈ at the current state (ABA); leaves K (θ - q) in self._tau_sp and the plates'
        generalised force in self._tau_env."""
        robot, tau = self.robot, self._tau
        if self.plates is not None:
            self.plates.generalized_force(self.q, self.dq, self._tau_env)
        kernels.link_torque(
            self.q, self.dq, self.theta, robot.K, robot.C_link, self._tau_env, self._tau_sp, tau
        )
        # Copy: Pinocchio's result lives in the Data and is overwritten by the next pass.
        np.copyto(self._ddq, pin.aba(robot.model, self._data, self.q, self.dq, tau))
        return self._ddq

    def _step_coefficients(self) -> None:
        """Constants of the implicit motor-velocity update (they depend on dt only)."""
        robot, dt = self.robot, self.dt
        denom = robot.J_m + dt * robot.f_v
        self._motor_keep = robot.J_m / denom
        self._motor_gain = dt / denom
        self._motor_slip = dt * robot.f_c / denom  # largest speed change Coulomb friction makes

    def _integrate(self, ddq: FloatArray, tau_m: FloatArray) -> None:
        """One semi-implicit Euler step of dt from the state whose q̈ (and τ_sp) were just
        computed by :meth:`_link_acceleration`.

        Motor: θ̇⁺ = soft_threshold(v, slip) with v the friction-free (viscous-implicit)
        velocity; soft_threshold(v, s) = v - clip(v, -s, s) is the exact solution of the
        set-valued Coulomb law over the step.
        """
        kernels.semi_implicit_step(
            self.q, self.dq, self.theta, self.dtheta, ddq, self._tau_sp, tau_m, self.dt,
            self._motor_keep, self._motor_gain, self._motor_slip,
        )  # fmt: skip

    # ----------------------------------------------------------------- running
    def trace(self, capacity: int) -> SimTrace:
        """Buffers for ``capacity`` ticks of :meth:`measure` / :meth:`advance`."""
        return SimTrace(self.robot, capacity, len(self.plates) if self.plates is not None else 0)

    def measure(self, k: int, t: float, tr: SimTrace, meas: Measurement) -> None:
        """The sensors at tick time ``t`` [s] of the current state: truth and measurements
        into row ``k`` of ``tr``, the measurement into ``meas`` (overwritten)."""
        robot = self.robot
        ddq = self._link_acceleration()
        # The sensors read the link's velocity at t_k. The semi-implicit step moves q with
        # the step's *new* velocity (q ← q + dt q̇⁺), so the state's q̇ is the velocity half
        # a step before t_k (a staggered grid, as leapfrog's), and the q samples move at
        # q̇ + dt/2 q̈ at t_k (second order). The truth row keeps the state's q̇ (the one the
        # dynamics were evaluated at: Eq. 1 holds on it exactly); the sensors (ω, ω × (ω × p))
        # take the trajectory's, or they lag the encoders by dt/2 q̈: 3 mm/s² RMS (1.3 x the
        # spec) on the UR5's wrist accelerometers on the calibration-arm run
        # (docs/identification.md, "Residual at the true mount").
        dq_k = self._dq_k
        np.multiply(ddq, 0.5 * self.dt, out=dq_k)
        dq_k += self.dq
        # ground truth and encoders at t_k (one compiled call: a dozen row copies)
        kernels.record_tick(
            k, self.q, self.dq, ddq, self.theta, self.dtheta, self._tau_env,
            robot.link_encoder_step, robot.motor_encoder_step,
            tr.tq, tr.tdq, tr.tddq, tr.ttheta, tr.tdtheta, tr.text, tr.mq, tr.mtheta,
        )  # fmt: skip
        if tr.contact_force.shape[1]:
            tr.contact_force[k] = self.plates.force  # type: ignore[union-attr]
        if tr.macc.shape[1]:
            x = self._x
            x[:, 0], x[:, 1], x[:, 2] = self.q, dq_k, ddq
            f_true, _ = self._acc_model.evaluate(x, jacobian=False)
            self._acc.step(t, f_true.reshape(-1), self._acc_out)
            tr.macc[k] = self._acc_out.reshape(-1, 3)
        if self._gyro_out.size:
            w_true, _ = self._gyro_model.evaluate(self._x, jacobian=False)
            self._gyro.step(t, w_true.reshape(-1), self._gyro_out)
            tr.mgyro[k, self._gyro_model.geometry.sensor] = self._gyro_out.reshape(-1, 3)
        if self._ref_out.size:
            self._ref.step(t, tr.text[k, self._ref_joints], self._ref_out)
            tr.mref[k, self._ref_joints] = self._ref_out
        meas.t = float(t)
        meas.q[:], meas.theta[:], meas.acc[:], meas.tau_ext_ref[:] = (
            tr.mq[k],
            tr.mtheta[k],
            tr.macc[k],
            tr.mref[k],
        )
        if meas.gyro is not None:
            meas.gyro[:] = tr.mgyro[k]

    def advance(self, k: int, t: float, tr: SimTrace, command: FloatArray) -> None:
        """Apply the motor torque ``command`` [N·m] (n,) over [t, t + Ts) after the
        :meth:`measure` of the same tick (which left q̈(t) for the first substep): saturated
        at ±torque_limit, applied value into ``tr.applied[k]``, logged value (with the
        current-sensing noise) into ``tr.mtau[k]``.

        Raises:
            SimulationError: the command is not n finite numbers, or the state diverged.
        """
        robot, n = self.robot, self.robot.n
        cmd = np.asarray(command, dtype=float)
        noise = self._torque_rng.standard_normal(n) * robot.motor_torque_noise
        if cmd.shape != (n,) or not kernels.apply_command(
            cmd, robot.torque_limit, noise, tr.applied[k], tr.mtau[k]
        ):
            raise SimulationError(
                f"controller returned {cmd!r} at t = {t:.4f} s; expected {n} finite "
                f"motor torques [N·m] in joint order {list(robot.joint_names)}"
            )
        tau_m = tr.applied[k]
        # integrate over [t_k, t_k + Ts); the first step reuses q̈(t_k)
        self._integrate(self._ddq, tau_m)
        for _ in range(self.substeps - 1):
            self._integrate(self._link_acceleration(), tau_m)
        if not math.isfinite(self.q.sum() + self.theta.sum()):  # NaN and inf propagate
            raise SimulationError(
                f"the state became non-finite at t = {t + self.Ts:.4f} s: q = "
                f"{self.q.tolist()}, theta = {self.theta.tolist()} (integration step "
                f"{self.dt} s; raise sim.substeps or check the model)"
            )

    def new_measurement(self) -> Measurement:
        """An empty :class:`Measurement` shaped for this robot."""
        n, ns = self.robot.n, len(self.robot.sensor_names)
        gyro = np.full((ns, 3), np.nan) if self._gyro_out.size else None
        return Measurement(
            0.0, np.empty(n), np.empty(n), np.empty((ns, 3)), np.full(n, np.nan), gyro
        )

    def run(
        self,
        controller: Controller,
        duration: float,
        *,
        progress: Callable[[int, int], None] | None = None,
        monitor: Callable[[float, FloatArray], None] | None = None,
        monitor_rate: float = 30.0,
    ) -> SimulationResult:
        """Simulate ``duration`` seconds from the current state (see :meth:`reset`).

        Args:
            controller: called once per tick with the measurement, returns τ_m [N·m], (n,).
            duration: simulated time [s]; the run has round(duration / Ts) ticks.
            progress: optional callback(done_ticks, total_ticks), called every 1000 ticks.
            monitor: optional callback(t [s], true q [rad] (n,)) for a live display, called
                at about ``monitor_rate`` [Hz] of simulated time (never once per tick: a
                meshcat update is a blocking round trip).
        """
        robot = self.robot
        N = round(duration / self.Ts)
        if N < 1:
            raise InputError(f"duration {duration} s is shorter than one tick Ts = {self.Ts} s")
        t = np.arange(N, dtype=float) * self.Ts
        tr = self.trace(N)
        meas = self.new_measurement()
        monitor_every = max(1, round(1.0 / (monitor_rate * self.Ts)))
        for k in range(N):
            self.measure(k, t[k], tr, meas)
            self.advance(k, t[k], tr, controller(meas))
            if monitor is not None and k % monitor_every == 0:
                monitor(float(t[k]), tr.tq[k])
            if progress is not None and (k % 1000 == 999 or k == N - 1):
                progress(k + 1, N)
        log = SeaLog(
            t=t,
            joint_names=robot.joint_names,
            sensor_names=robot.sensor_names,
            q=tr.mq,
            theta=tr.mtheta,
            tau_m=tr.mtau,
            acc=tr.macc,
            tau_ext_ref=tr.mref if self._ref_joints.any() else None,
            truth=TrueState(q=tr.tq, dq=tr.tdq, ddq=tr.tddq, theta=tr.ttheta, tau_ext=tr.text),
            gyro=tr.mgyro if self._gyro_out.size else None,
        )
        meta: dict[str, object] = {
            "robot": robot.config.name,
            "seed": self.seed,
            "substeps": self.substeps,
            "contacts": self.plates is not None,
            "joint_limits_left": limit_excursions(robot, t, tr.tq),
        }
        return SimulationResult(log, tr.contact_force, tr.applied, tr.tdtheta, meta)


class SimTrace:
    """Per-tick buffers of a run (N ticks): truth, encoders, sensors, commands."""

    def __init__(self, robot: SeaRobot, N: int, n_contacts: int):
        n, ns = robot.n, len(robot.sensor_names)
        self.tq, self.tdq, self.tddq = np.empty((N, n)), np.empty((N, n)), np.empty((N, n))
        self.ttheta, self.tdtheta, self.text = np.empty((N, n)), np.empty((N, n)), np.empty((N, n))
        self.mq, self.mtheta, self.mtau = np.empty((N, n)), np.empty((N, n)), np.empty((N, n))
        self.macc = np.empty((N, ns, 3))
        self.mgyro = np.full((N, ns, 3), np.nan)  # rows of sensors without a gyro stay NaN
        self.mref = np.full((N, n), np.nan)
        self.applied = np.empty((N, n))
        self.contact_force = np.zeros((N, n_contacts))
