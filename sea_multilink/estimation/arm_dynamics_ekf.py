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
Loan's method, as the kinematic filters' (:func:`~.ekf.discretise`). An exponential
integrator, not Euler: light, stiff joints have ω Ts up to ~0.5 (issue #13), where Euler's
step grows the oscillation.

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

from sea_multilink.estimation.arm_ekf import ArmEKF
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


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

    def _jacobians(self, theta: FloatArray) -> None:
        """q̈ = f(x; θ) (n,), J = ∂f/∂[q, q̇, τ_ext] (n, 3n) and M⁻¹ at the state ``xd``,
        into ``_ddq``, ``_J``, ``_Minv``."""
        n = self.n
        x = self.xd
        q, dq, tau = x[:n], x[n : 2 * n], x[2 * n :]
        u = self.K * (theta - q) - self.C_link * dq - tau
        d_dq, d_dv, Minv = pin.computeABADerivatives(self._model, self._data, q, dq, u)
        self._ddq, self._Minv = self._data.ddq.copy(), Minv
        # u depends on the state too: ∂u/∂q = -K, ∂u/∂q̇ = -C_link, ∂u/∂τ_ext = -I
        self._J = np.hstack([d_dq - Minv * self.K, d_dv - Minv * self.C_link, -Minv])

    def _at_posterior(self) -> None:
        """The model at the posterior and the last θ (the next prediction linearises there),
        and the kinematic view (q, q̇, f(x; θ), 0) into ``x``."""
        n = self.n
        self._jacobians(self.theta)
        v = self.kin.x
        v[:, 0], v[:, 1], v[:, 2], v[:, 3] = self.xd[:n], self.xd[n : 2 * n], self._ddq, 0.0

    def predict(self, theta: FloatArray) -> None:
        """x⁻, P⁻ over one tick with θ going from the last tick's to ``theta`` (n,) [rad]."""
        n, S, Ts = self.n, 3 * self.n, self.Ts
        F = np.zeros((S, S))  # at the posterior (_at_posterior)
        F[:n, n : 2 * n] = np.eye(n)
        F[n : 2 * n] = self._J
        f0 = np.concatenate([self.xd[n : 2 * n], self._ddq, np.zeros(n)])
        Minv = self._Minv
        B = np.zeros((S, n))  # ∂f/∂θ
        B[n : 2 * n] = Minv * self.K
        # augmented [y; σ; μ]: y' = F y + (b/α) σ + (f0/β) μ, σ' = (α/β) μ, with σ = α t,
        # μ = β constant, so y(Ts) = E[:S, S+1] β is the exact linearised step for the forcing
        # f0 + B Δθ t / Ts. α and β bring the forcing columns to F's size: expm's scaling and
        # squaring follows the matrix's norm, which large columns would inflate for nothing
        b = B @ (theta - self.theta) / Ts
        nF = _norm1(F) or 1.0 / Ts
        alpha = _norm1(b) / nF or 1.0
        beta = max(_norm1(f0) / nF, alpha / nF)
        Z = np.zeros((S + 2, S + 2))
        Z[:S, :S] = F
        Z[:S, S] = b / alpha
        Z[:S, S + 1] = f0 / beta
        Z[S, S + 1] = alpha / beta
        E = expm_small(Z * Ts)
        A = E[:S, :S]
        self.xd += E[:S, S + 1] * beta
        # Van Loan: continuous Q_c (w_u through M⁻¹ on q̈, w_τ on τ_ext), scaled likewise
        Qc = np.zeros((S, S))
        Qc[n : 2 * n, n : 2 * n] = (Minv * self.torque_psd) @ Minv.T
        Qc[2 * n :, 2 * n :] = np.diag(self.tau_psd)
        sq = _norm1(Qc) / nF or 1.0
        V = np.zeros((2 * S, 2 * S))
        V[:S, :S], V[:S, S:], V[S:, S:] = -F, Qc / sq, F.T
        EV = expm_small(V * Ts)
        Q = A @ EV[:S, S:] * sq
        # the motor encoder's quantisation, white per tick, through K and M⁻¹ (first order)
        G = Ts * B
        Q += (G * self.theta_var) @ G.T
        self.Pd[:] = A @ self.Pd @ A.T + 0.5 * (Q + Q.T)
        self.theta[:] = theta

    def correct(self, z: FloatArray, used: NDArray[np.bool_]) -> bool:
        """Update on the used entries of z (n, m) (the kinematic filter's layout); returns
        False (the prior kept) when the posterior had a non-finite entry."""
        n = self.n
        self._jacobians(self.theta)  # at the prior
        kin = self.kin
        kin.x[:, 0], kin.x[:, 1], kin.x[:, 2], kin.x[:, 3] = (
            self.xd[:n], self.xd[n : 2 * n], self._ddq, 0.0
        )  # fmt: skip
        kin.measurement()
        H4 = kin.predicted[1]
        # chain rule: the kinematic H's q̈ columns through f, plus its q and q̇ columns
        H = self._H
        np.matmul(H4[:, :, 2::4], self._J, out=H)
        H[:, :, :n] += H4[:, :, 0::4]
        H[:, :, n : 2 * n] += H4[:, :, 1::4]
        kin.joseph(self.xd, self.Pd, H, z, used, self._x_post, self._P_post)
        ok = bool(np.isfinite(self._x_post).all() and np.isfinite(self._P_post).all())
        if ok:
            self.xd[:], self.Pd[:] = self._x_post, self._P_post
        self._at_posterior()
        return ok

    def tick(self, z: FloatArray, used: NDArray[np.bool_], theta: FloatArray) -> bool:
        """:meth:`predict` to this tick's motor angle θ (n,) [rad], then :meth:`correct`."""
        self.predict(theta)
        return self.correct(z, used)


def _norm1(a: FloatArray) -> float:
    """The 1-norm (largest column sum of |a|; of a vector, the sum of |a|)."""
    return float(np.abs(a).sum(axis=0).max())


#: Taylor terms of :func:`expm_small` after scaling to a 1-norm of at most 1/2: the
#: remainder is below 0.5¹³/13! ≈ 2e-14 of the scaled matrix's exponential.
_TAYLOR_TERMS = 12


def expm_small(Z: FloatArray) -> FloatArray:
    """e^Z of a small square matrix by scaling and squaring a Taylor series (matrix products
    only).

    Why not ``scipy.linalg.expm``: its Padé form solves a linear system, and on this
    machine's threaded LAPACK that costs 1.6 ms for an 11 x 11 matrix under load (45 µs
    single-threaded); products of these sizes stay at 2-7 µs. tests/test_arm_dynamics.py
    checks it against scipy's.
    """
    nZ = _norm1(Z)
    s = max(0, int(np.ceil(np.log2(nZ / 0.5)))) if nZ > 0.5 else 0
    Y = Z / 2.0**s
    eye = np.eye(len(Z))
    E = eye + Y / _TAYLOR_TERMS
    for k in range(_TAYLOR_TERMS - 1, 0, -1):  # Horner: I + Y (I + Y/2 (I + ...))
        E = eye + (Y @ E) / k
    for _ in range(s):
        E = E @ E
    return E
