"""The model-based arm filter (``estimation.filter: arm-dynamics``): a Kalman-filter
disturbance observer over the whole arm, fused with every encoder and link sensor.

State: x = [q (n), q̇ (n), τ_ext (n)] (3n). Process model: the link-side dynamics (Eq. 3)
with the measured motor angle θ as its input and τ_ext a random walk,

    q̈ = f(q, q̇, τ_ext; θ) = M(q)⁻¹ (K (θ - q) - C_link q̇ - τ_ext - C(q, q̇) q̇ - g(q))   (ABA)
    dτ_ext/dt = w_τ,   E[w_τ w_τᵀ] = diag(σ_τ²) δ(t)              [σ_τ²: N²m²/s]

plus a white generalised force w_u of density σ_u² [N²m²·s] on the right-hand side (what the
model leaves out: friction not in C_link, inertia errors), and the motor encoder's
quantisation (variance δθ²/12 per tick) entering through K.

Prediction over one tick (θ taken as a ramp from the last tick's to this tick's value):
the linearisation F = ∂f/∂x at the posterior (Pinocchio's ABA derivatives: ∂q̈/∂q, ∂q̈/∂q̇,
M⁻¹) integrated exactly for the affine forcing, x⁻ = x + ∫₀^Ts e^{F s} ds f(x) + the ramp's
term, by one matrix exponential of the augmented (3n + 2) system; A = e^{F Ts}; Q by Van
Loan's method, as the kinematic filters' (:func:`~.ekf.discretise`); compiled
(:func:`~.dynamics_kernels.dynamics_predict`). An exponential integrator, not Euler: light,
stiff joints have ω Ts up to ~0.5 (issue #13), where Euler's step grows the oscillation.

Measurements: exactly those of the kinematic arm filter (:class:`~.arm_ekf.ArmEKF`, whose
layout, masks, R, NIS and whole-tree accelerometer and gyro models this filter uses): h at
(q, q̇, q̈ = f(x⁻; θ)), and H = ∂h/∂x by the chain rule through f (∂h/∂q + ∂h/∂q̈ ∂f/∂q, ...,
∂h/∂τ_ext = -∂h/∂q̈ M⁻¹). Update: the same Joseph form (:meth:`ArmEKF.joseph`).

Outputs: the kinematic view ``x`` (n, 4) = (q̂, q̇̂, q̈̂ = f(x̂; θ), 0), which the online
estimator reads as it reads the kinematic filter's state, so DE (Eq. 9) on it returns this
filter's τ̂_ext (the same model, inverted: tested), and ``tau_ext`` with its covariance
``tau_ext_cov``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.estimation import dynamics_kernels
from sea_multilink.estimation.arm_ekf import ArmEKF
from sea_multilink.motion.scenario import home_pose
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

#: The default random walk of τ_ext, as a force at the links [N²/s]: σ_τ,j² =
#: TAU_EXT_FORCE_PSD · ℓ_j², with ℓ_j the lever of joint j (:func:`joint_levers`): a contact
#: force moves each joint's torque by its lever, so a wrist roll's τ_ext moves little and a
#: shoulder's a lot. Chosen on arm3 (its proximal joints at about 1 N²m²/s; docs/estimation.md,
#: "The model-based arm filter").
TAU_EXT_FORCE_PSD = 3.0
#: The smallest lever [m] (a joint whose downstream bodies' centres of mass sit on its axis,
#: a wrist roll, still feels forces at a tool's size).
MIN_LEVER = 0.05


def joint_levers(robot: SeaRobot, q: FloatArray) -> FloatArray:
    """ℓ_j [m] (n,): the largest distance from joint j's axis to the centre of mass of a body
    it moves, at q [rad], i.e. the largest norm of column j of a body's centre-of-mass linear
    Jacobian (v_c = v_o + ω × r, so J_c = J_v − [r]× J_ω, LOCAL_WORLD_ALIGNED)."""
    model, data = robot.model, robot.new_data()
    pin.computeJointJacobians(model, data, q)
    lever = np.zeros(robot.n)
    for b in range(1, model.njoints):
        J = pin.getJointJacobian(model, data, b, pin.LOCAL_WORLD_ALIGNED)
        r = data.oMi[b].rotation @ model.inertias[b].lever
        Jc = J[:3] - np.cross(r, J[3:].T).T  # ω × r = −r × ω per column
        lever = np.maximum(lever, np.linalg.norm(Jc, axis=0))
    return lever


def default_tau_ext_psd(robot: SeaRobot) -> FloatArray:
    """σ_τ² per joint [N²m²/s] (n,): TAU_EXT_FORCE_PSD · max(ℓ_j, MIN_LEVER)² at the home
    pose."""
    return TAU_EXT_FORCE_PSD * np.maximum(joint_levers(robot, home_pose(robot)), MIN_LEVER) ** 2


class ArmDynamicsEKF:
    """The model-based arm filter (module docstring).

    Args:
        robot: the model the filter believes (M, C, g, K, C_link, encoder steps).
        kinematic: a kinematic arm filter of the same robot and sensors: this filter uses its
            measurement model, layout, R and diagnostics (its own state is not used).
        tau_psd: σ_τ² per joint (n,) [N²m²/s], the random walk of τ_ext.
        torque_psd: σ_u² per joint (n,) [N²m²·s], the white generalised force of the model's
            error.
    """

    def __init__(
        self, robot: SeaRobot, kinematic: ArmEKF, tau_psd: FloatArray, torque_psd: FloatArray
    ):
        n = robot.n
        self.n, self.kin = n, kinematic
        self._model, self._data = robot.model, robot.new_data()
        self.Ts = robot.config.Ts
        self.K, self.C_link = robot.K.copy(), robot.C_link.copy()
        self.tau_psd = np.broadcast_to(np.asarray(tau_psd, float), (n,)).copy()
        self.torque_psd = np.broadcast_to(np.asarray(torque_psd, float), (n,)).copy()
        self.theta_var = robot.motor_encoder_step**2 / 12.0
        S = 3 * n
        self.xd = np.zeros(S)  # [q, q̇, τ_ext]
        self.Pd = np.zeros((S, S))
        self._x_post, self._P_post = np.zeros(S), np.zeros((S, S))
        self._H = np.zeros((n, kinematic.m, S))
        self.theta = np.zeros(n)  # the motor angle of the last tick [rad]
        # the model at the last linearisation point (:meth:`_jacobians`): q̈, ∂q̈/∂x, M⁻¹
        self._ddq, self._J, self._Minv = np.zeros(n), np.zeros((n, S)), np.zeros((n, n))
        # diagnostics: the kinematic filter's arrays (its joseph writes them)
        self.nis, self.n_used = kinematic.nis, kinematic.n_used
        self.nis_encoder, self.nis_accel = kinematic.nis_encoder, kinematic.nis_accel
        self.nis_gyro = kinematic.nis_gyro

    @property
    def x(self) -> FloatArray:
        """(q̂, q̇̂, q̈̂, 0) per joint, (n, 4): the kinematic view of the last tick (updated in
        place)."""
        return self.kin.x

    @property
    def tau_ext(self) -> FloatArray:
        """τ̂_ext [N·m] (n,), the posterior's (a view)."""
        return self.xd[2 * self.n :]

    @property
    def tau_ext_cov(self) -> FloatArray:
        """Its covariance [N²m²] (n, n) (a view)."""
        n = self.n
        return self.Pd[2 * n :, 2 * n :]

    def initialise(
        self, q: FloatArray, theta: FloatArray, q_std: FloatArray, dq_std: float,
        tau_std: FloatArray,
    ) -> None:  # fmt: skip
        """Start at q (n,) [rad] within ``q_std`` (n,), at rest within ``dq_std`` [rad/s],
        with τ_ext = K(θ - q) - g(q) (the static balance of the spring and gravity) within
        ``tau_std`` (n,) [N·m]; θ (n,) [rad] the motor angle now."""
        n = self.n
        self.theta[:] = theta
        g = pin.computeGeneralizedGravity(self._model, self._data, q)
        self.xd[:] = np.concatenate([q, np.zeros(n), self.K * (theta - q) - g])
        self.Pd[:] = np.diag(
            np.concatenate([np.square(q_std), np.full(n, dq_std**2), np.square(tau_std)])
        )
        self._at_posterior()

    def _link_force(self, theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """q, q̇ (views of the state) and the generalised force on the links,
        u = K (θ - q) - C_link q̇ - τ_ext [N·m] (n,), at motor angle θ."""
        n, x = self.n, self.xd
        q, dq, tau = x[:n], x[n : 2 * n], x[2 * n :]
        return q, dq, self.K * (theta - q) - self.C_link * dq - tau

    def _set_view(self, ddq: FloatArray) -> None:
        """The kinematic view (q, q̇, q̈, 0) of the state, with q̈ = ``ddq``, into ``x``."""
        n, v = self.n, self.kin.x
        v[:, 0], v[:, 1], v[:, 2], v[:, 3] = self.xd[:n], self.xd[n : 2 * n], ddq, 0.0

    def _jacobians(self, theta: FloatArray) -> None:
        """q̈ = f(x; θ) (n,), J = ∂f/∂[q, q̇, τ_ext] (n, 3n) and M⁻¹ at the state ``xd``,
        into ``_ddq``, ``_J``, ``_Minv``."""
        n = self.n
        q, dq, u = self._link_force(theta)
        d_dq, d_dv, Minv = pin.computeABADerivatives(self._model, self._data, q, dq, u)
        self._ddq[:], self._Minv[:] = self._data.ddq, Minv
        # u depends on the state too: ∂u/∂q = -K, ∂u/∂q̇ = -C_link, ∂u/∂τ_ext = -I
        J = self._J
        J[:, :n] = d_dq - Minv * self.K
        J[:, n : 2 * n] = d_dv - Minv * self.C_link
        J[:, 2 * n :] = -Minv

    def _at_posterior(self) -> None:
        """The kinematic view (q, q̇, f(x; θ), 0) of the state and the last θ into ``x``."""
        q, dq, u = self._link_force(self.theta)
        self._set_view(pin.aba(self._model, self._data, q, dq, u))

    def predict(self, theta: FloatArray) -> None:
        """x⁻, P⁻ over one tick with θ going from the last tick's to ``theta`` (n,) [rad]
        (:func:`~.dynamics_kernels.dynamics_predict`, from the model linearised at the
        posterior: its state and last θ, nothing cached, so a caller may set them)."""
        self._jacobians(self.theta)
        dynamics_kernels.dynamics_predict(
            self.xd, self.Pd, self._J, self._ddq, self._Minv, self.K, theta - self.theta,
            self.Ts, self.tau_psd, self.torque_psd, self.theta_var,
        )  # fmt: skip
        self.theta[:] = theta

    def correct(self, z: FloatArray, used: NDArray[np.bool_]) -> bool:
        """Update on the used entries of z (n, m) (the kinematic filter's layout); returns
        False (the prior kept) when the posterior had a non-finite entry."""
        self._jacobians(self.theta)  # at the prior
        self._set_view(self._ddq)
        kin = self.kin
        kin.measurement()
        dynamics_kernels.chain_rule(kin.predicted[1], self._J, self._H)
        kin.joseph(self.xd, self.Pd, self._H, z, used, self._x_post, self._P_post)
        ok = bool(np.isfinite(self._x_post).all() and np.isfinite(self._P_post).all())
        if ok:
            self.xd[:], self.Pd[:] = self._x_post, self._P_post
        self._at_posterior()
        return ok

    def tick(self, z: FloatArray, used: NDArray[np.bool_], theta: FloatArray) -> bool:
        """:meth:`predict` to this tick's motor angle θ (n,) [rad], then :meth:`correct`."""
        self.predict(theta)
        return self.correct(z, used)
