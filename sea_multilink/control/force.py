"""Per-joint force/position controller composing the DOB, the resonance-ratio loop, the
disturbance compensation and the motor-side position PD (the paper's Figure 11 per joint).

Each tick (one :class:`~sea_multilink.measurement.Measurement`):

1. The online estimator it is given (EKF + DE, built on the robot as the software believes it
   is) gives q̂, q̇̂, q̈̂ and τ̂_ext (Eq. 9).
2. The motor velocity θ̇̂ of the force law and the DOB comes from the motor encoder
   (:class:`MotorVelocity`: backward difference + low-pass at ``force_velocity_cutoff``; the
   position law has its own at ``velocity_cutoff``), the spring torque τ_sp = K (θ - q) from
   the two encoders.
3. The effective link inertia of each joint is J_j = M_jj(q̂) (CRBA at q̂, every tick) times
   ``J_link_scale`` (1 = the model; other values emulate an inertia error); the gains of
   Eq. 30 are recomputed from it (the design poles scale with ω_link(q)). Gravity and
   Coriolis are part of τ_dis, the inertial coupling Σ_{i≠j} M_ji q̈_i (off-diagonal M(q̂)
   times the EKF's q̈̂) is taken out of it (compensation.py; ``coupling_in_disturbance``).
4. Force law, by ``kind``:
   - ``"rr+comp"``: a = resonance-ratio law (Eq. 28 structure) + compensation (Eq. 32),
     τ_m = J_mn a + τ_sp + d̂ (DOB, or the nominal friction model when the DOB is off);
   - ``"rr"``: the same without the compensation (the paper's Figure 9 alone);
   - ``"pd"``: plain PD on the output torque, τ_m = g + τ_d + k_p (τ_d - τ_out) - k_d τ̇_out,
     τ_out = τ_sp - g(q̂) from the encoders (the paper's "before").
   The feedback τ_out of the resonance-ratio loop is τ̂_ext of DE.
5. Position law: :class:`MotorPositionPD` (Tomei) on q_ref(t).
6. Per joint, ``force_mask(t)`` picks the force or the position law, through
   :class:`BumplessTransfer`; the result is clipped to the torque limit, and that clipped
   torque is what the DOB sees at the next tick.

Every law runs every tick on every joint (cheap: vectors of n), so filters are warm at a switch.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from sea_multilink.control import compensation as comp
from sea_multilink.control import resonance_ratio as rr
from sea_multilink.control.dob import MotorDisturbanceObserver
from sea_multilink.control.position import BumplessTransfer, MotorPositionPD, MotorVelocity
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import OnlineEstimator
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

CONTROLLER_KINDS = ("pd", "rr", "rr+comp")

#: Velocity [rad/s] over which the no-DOB friction feed-forward's sign(θ̇) is smoothed (tanh):
#: well below the motor speeds of a force step, well above the encoder's velocity noise.
COULOMB_SMOOTHING = 0.01


@dataclass(frozen=True)
class ForceControlSettings:
    """Settings of :class:`ForceController` (SI units).

    Attributes:
        kind: ``"pd"``, ``"rr"`` or ``"rr+comp"``.
        poles: the four closed-loop poles in units of -ω_link (Eq. 29; default the paper's).
        dob: use the motor-side DOB (else the nominal friction f_v θ̇ + f_c tanh(θ̇ / v_c),
            v_c = ``COULOMB_SMOOTHING``).
        dob_cutoff: DOB cutoff g [rad/s].
        dis_cutoff_ratio: cutoff of the disturbance's non-environment part (compensation.py),
            in units of ω_link at the start pose. 20: on the rig with the plate half as stiff
            as designed the step overshoots 7.6 % (10.6 % at 10; the linearised loop predicts
            7.7 % and 10.7 %), with no change on arm3 or the Panda (docs/control.md).
        J_link_scale: factor on the design link inertia (robustness studies).
        online_inertia: recompute J_link = M_jj(q̂) every tick (else keep the start value).
        pd_kp: plain PD force gain [-]. pd_kd: its derivative gain [s].
        switch_time_constant: decay T of the bump-free offset [s].
        velocity_cutoff: low-pass cutoff of the position loops' motor velocity estimate [Hz].
        force_velocity_cutoff: low-pass cutoff of the force loop's motor velocity estimate
            [Hz]. The K_D θ̇ damping of the motor mode comes through it: at 60 Hz its phase lag
            destabilised arm3's shoulder with the paper's poles (docs/control.md, "Why arm3
            was unstable"); 200 Hz keeps the motor mode damped on every bundled robot.
        coupling_in_disturbance: keep the inertial coupling Σ_{i≠j} M_ji q̈̂_i in τ_dis, the
            former design (τ_dis = K (θ - q̂) - J_link q̈̂). With it the Z1's held wrist is
            unstable at the paper's poles and the UR5 overshoots 11.4 %; kept for the analysis
            that shows it (scripts/arm_loop_analysis.py, docs/control.md). No effect on one
            joint.
    """

    kind: str = "rr+comp"
    poles: tuple[float, float, float, float] = rr.PAPER_POLES
    dob: bool = True
    dob_cutoff: float = 250.0
    dis_cutoff_ratio: float = 20.0
    J_link_scale: float = 1.0
    online_inertia: bool = True
    pd_kp: float = 2.0
    pd_kd: float = 0.005
    switch_time_constant: float = 0.05
    velocity_cutoff: float = 60.0
    force_velocity_cutoff: float = 200.0
    coupling_in_disturbance: bool = False

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLER_KINDS:
            raise InputError(
                f"controller kind {self.kind!r} unknown; use one of {CONTROLLER_KINDS}"
            )
        if not self.J_link_scale > 0:
            raise InputError(f"J_link_scale must be > 0, got {self.J_link_scale}")


class ForceController:
    """Force control on the joints ``force_mask(t)`` selects, position control on the others.

    Args:
        robot: the NOMINAL robot (model for the estimator, gravity and the design).
        q_ref: link position reference q_d(t) [rad] (n,) for the position law.
        tau_ref: force reference τ_d(t) [N·m] (n,) (torque on the environment, Eq. 1 sign).
        force_mask: t -> bool (n,), True where the joint is under force control.
        K_env: design environment stiffness per joint [N·m/rad] (n,) (> 0).
        estimator: the online estimator the loop reads (q̂, q̇̂, q̈̂, τ̂_ext); it must be built on
            a robot with the same joints. The controller steps it once per tick.
        settings: :class:`ForceControlSettings`.
        pose_term: optional (t, q̂) -> (n,) [N·m] added to ``tau_ref(t)``: a reference that
            depends on the estimated pose q̂ [rad] (the contact-force reference of several
            force joints with its posture term, ``contact_force.ContactForceReference``).
        env_projector: optional (n, n) projector P [-]: the compensation's environment model
            (compensation.py: K_env q̂ in τ_dis, K_env q̇̂ and K_env q̈̂ for s τ_dis and s² τ_dis)
            becomes K_env ⊙ (P q̂) and its derivatives (default: P = I, every joint its own
            plate). Several force joints on one contact need it: the plate pushes only along
            J_n, and on the null space of J_n the model's stiffness is a plate that is not
            there, whose s-term is a negative damping: (c₂ - K_env/K) q̈ + (c₃ - c₁ K_env/K)
            ω_l q̇ = K_P (τ_d - τ_out) in free space, unstable once K_env > (c₃/c₁) K (arm3's
            elbow, K_env 1003 against K = 600 N·m/rad; docs/control.md).

    ``tau_d`` holds the last τ_d [N·m] (n,) (what the log's ``tau_d.<joint>`` records).
    """

    def __init__(
        self,
        robot: SeaRobot,
        q_ref: Callable[[float], FloatArray],
        tau_ref: Callable[[float], FloatArray],
        force_mask: Callable[[float], BoolArray],
        K_env: ArrayLike,
        estimator: OnlineEstimator,
        settings: ForceControlSettings | None = None,
        pose_term: Callable[[float, FloatArray], FloatArray] | None = None,
        env_projector: ArrayLike | None = None,
    ):
        self.robot = robot
        self.pose_term = pose_term
        n = robot.n
        self.env_projector: FloatArray | None = None
        if env_projector is not None:
            P = np.asarray(env_projector, float)
            if P.shape != (n, n) or not np.allclose(P @ P, P, atol=1e-9):
                raise InputError(
                    f"env_projector must be an ({n}, {n}) projector (P P = P), got shape {P.shape}"
                )
            self.env_projector = P.copy()
        self._q_env = np.zeros(n)
        self._data = robot.new_data()
        self.settings = s = settings or ForceControlSettings()
        n, Ts = robot.n, robot.config.Ts
        self.K_env = np.broadcast_to(np.asarray(K_env, float), (n,)).copy()
        if not np.all(np.isfinite(self.K_env) & (self.K_env > 0)):
            raise InputError(f"K_env must be > 0 per joint [N·m/rad], got {self.K_env.tolist()}")
        self.q_ref, self.tau_ref, self.force_mask = q_ref, tau_ref, force_mask
        for name, f in (("q_ref", q_ref), ("tau_ref", tau_ref), ("force_mask", force_mask)):
            shape = np.shape(f(0.0))
            if shape != (n,):
                raise InputError(
                    f"{name}(t) must return one value per joint {list(robot.joint_names)}, "
                    f"shape ({n},); got shape {shape}"
                )
        if tuple(estimator.robot.joint_names) != tuple(robot.joint_names):
            raise InputError(
                f"the estimator's robot has joints {list(estimator.robot.joint_names)}, the "
                f"controller's {list(robot.joint_names)}: build both on the same robot"
            )
        self.estimator = estimator
        self.position = MotorPositionPD(robot, q_ref, velocity_cutoff=s.velocity_cutoff)
        self.velocity = MotorVelocity(Ts, s.force_velocity_cutoff, n)
        self.dob = MotorDisturbanceObserver(robot.J_m, s.dob_cutoff, Ts)
        self._J = np.zeros(n)  # J_link per joint [kg·m²]
        self._M_off = np.zeros((n, n))  # M(q̂) without its diagonal [kg·m²]
        self._coupling = np.zeros(n)  # Σ_{i≠j} M_ji q̈̂_i [N·m]
        self._inertia(robot.neutral())
        self.gains = rr.design(robot.K, self._J, self.K_env, s.poles)
        self.dis_filter = comp.DisturbanceFilter(s.dis_cutoff_ratio * self.gains.omega_link, Ts, n)
        self.switch = BumplessTransfer(n, s.switch_time_constant)
        self._J_started = False
        self._tau_prev = np.zeros(n)
        self._tau_sp = np.zeros(n)
        self._tau_dis = np.zeros(n)
        self._dtau_dis = np.zeros(n)
        self._ddtau_dis = np.zeros(n)
        self._a = np.zeros(n)
        self._a_comp = np.zeros(n)
        self._tau_force = np.zeros(n)
        self._g = np.zeros(n)
        self._dtau = np.zeros(n)
        self.tau_dis = self._tau_dis  # last τ_dis [N·m] (read-only view for logging)
        self.tau_d = np.zeros(n)  # last τ_d [N·m]

    def _inertia(self, q: FloatArray) -> None:
        """J_link = J_link_scale · M_jj(q) and the off-diagonal part of M(q) (symmetric;
        Pinocchio's ``crba`` fills the upper triangle) into ``_J``, ``_M_off``."""
        M = pin.crba(self.robot.model, self._data, q)
        np.multiply(self.settings.J_link_scale, np.diag(M), out=self._J)
        upper = np.triu(M, 1)
        np.add(upper, upper.T, out=self._M_off)

    def memory(self) -> dict[str, FloatArray]:
        """The arrays that carry the loop's state from one tick to the next (views, not copies):
        the joint filters' states, the motor velocity filter's last θ and θ̇̂, the DOB's and the
        disturbance filter's states and the torque of the last tick. The filters' covariances
        and the once-set flags are left out (constant in steady state). Used to linearise the
        closed loop (``experiments/loop_analysis.py``); valid after the first call.
        """
        pv, fv = self.position.velocity, self.velocity
        if pv.theta_prev is None or fv.theta_prev is None:
            raise InputError("ForceController.memory(): call the controller once first")
        return {
            **self.estimator.filter_memory(),
            "theta_prev": pv.theta_prev,
            "dtheta": pv.dtheta,
            "force.theta_prev": fv.theta_prev,
            "force.dtheta": fv.dtheta,
            "dob.z": self.dob.z,
            "dis.rest": self.dis_filter.rest,
            "tau_prev": self._tau_prev,
        }

    def __call__(self, meas: Measurement) -> FloatArray:
        robot, s = self.robot, self.settings
        est = self.estimator.step(meas)
        tau_pos = self.position(meas)
        dtheta = self.velocity.update(meas.theta)
        K = robot.K
        tau_sp = self._tau_sp
        np.subtract(meas.theta, meas.q, out=tau_sp)
        tau_sp *= K
        if s.online_inertia or not self._J_started:
            self._inertia(est.q)
            self._J_started = True
            self.gains = rr.design(robot.K, self._J, self.K_env, s.poles)
        # link-side disturbance: everything but the link's inertia row (compensation.py)
        if s.coupling_in_disturbance:
            self._coupling[:] = 0.0
        else:
            np.matmul(self._M_off, est.ddq, out=self._coupling)
        comp.disturbance(
            K, self._J, self.K_env, meas.theta, est.q, est.dq, est.ddq,
            self._tau_dis, self._dtau_dis, self._ddtau_dis, self._coupling,
        )  # fmt: skip
        q_env = est.q
        P = self.env_projector
        if P is not None:  # the environment model along P only (env_projector)
            q_env = self._q_env
            np.matmul(P, est.q, out=q_env)
            np.multiply(self.K_env, P @ est.dq, out=self._dtau_dis)
            np.multiply(self.K_env, P @ est.ddq, out=self._ddtau_dis)
        self.dis_filter.step(self._tau_dis, self.K_env, q_env)
        self.dob.update(self._tau_prev, tau_sp, dtheta)
        tau_d = self.tau_d
        tau_d[:] = self.tau_ref(meas.t)
        if self.pose_term is not None:
            tau_d += self.pose_term(meas.t, est.q)
        out = self._tau_force
        if s.kind == "pd":
            self._g[:] = pin.computeGeneralizedGravity(robot.model, self._data, est.q)
            np.subtract(tau_sp, self._g, out=self._dtau)  # τ_out from the encoders
            out[:] = self._g + tau_d + s.pd_kp * (tau_d - self._dtau)
            out -= s.pd_kd * K * (dtheta - est.dq)  # d/dt τ_sp
        else:
            a = rr.acceleration(self.gains, tau_d, est.tau_de, dtheta, est.dq, tau_sp, self._a)
            if s.kind == "rr+comp":
                a += comp.acceleration(
                    self._tau_dis, self._dtau_dis, self._ddtau_dis, K, self.gains.K_D,
                    self.gains.K_r, self._a_comp,
                )  # fmt: skip
            if s.dob:
                self.dob.torque(a, tau_sp, out)
            else:
                out[:] = robot.J_m * a + tau_sp + robot.f_v * dtheta
                out += robot.f_c * np.tanh(dtheta / COULOMB_SMOOTHING)
        mask = np.asarray(self.force_mask(meas.t), bool)
        tau = self.switch.select(meas.t, mask, tau_pos, out)
        np.clip(tau, -robot.torque_limit, robot.torque_limit, out=self._tau_prev)
        return self._tau_prev.copy()


def joint_env_stiffness(robot: SeaRobot, contact: int, q: FloatArray) -> FloatArray:
    """K_env per joint [N·m/rad] of a plate at pose q: k (n · ∂p/∂q_j)² (0 for joints that do
    not move the contact point along the plate's normal)."""
    if not 0 <= contact < len(robot.contact_names):
        raise InputError(f"contact index {contact} out of range; robot has {robot.contact_names}")
    plate = robot.config.contacts[contact]
    nrm = np.asarray(plate.plate.normal, float)
    nrm /= np.linalg.norm(nrm)
    J = robot.contact_jacobian(q, contact)
    return plate.stiffness * (nrm @ J) ** 2


__all__ = [
    "CONTROLLER_KINDS",
    "ForceControlSettings",
    "ForceController",
    "joint_env_stiffness",
]
