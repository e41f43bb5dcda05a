"""One extended Kalman filter per joint (Eq. 18-27), all joints stepped together.

State of joint i: x = [q, q̇, q̈, dq̈/dt] with the paper's continuous model ẋ = F x + G w
(Eq. 18), w the jerk rate, white with spectral density σ² [rad²/s⁷]. Discretised exactly
at Ts: A = expm(F Ts) (Eq. 23) and Q = ∫₀^Ts e^{Fτ} G σ² Gᵀ e^{Fᵀτ} dτ (Eq. 27) by Van Loan's
method (one matrix exponential of the block matrix [[-F, G σ² Gᵀ], [0, Fᵀ]] Ts).

Measurements of joint i: its link encoder and the 3 axes of each accelerometer its filter
uses (Eq. 19), padded to the same number m for all joints. An entry that is masked (no new
sample, saturated axis, NaN or inf input, a joint with fewer sensors) gets a zero row in H
and a zero innovation: it carries no information and the filter's numbers are those of the
filter that never saw it. The covariance update is Joseph's form, then symmetrised, so P
stays symmetric positive definite.

Why not filterpy: its ExtendedKalmanFilter costs 25-40 µs per joint per update here and
steps one filter at a time; this bank does the same algebra (the same Joseph update as
filterpy's ``update``, on the used measurements only) for all joints in one compiled call
(:mod:`sea_multilink.estimation.kernels`). The test suite checks that both give the same
numbers to 1e-10 on the same data.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from sea_multilink.estimation import kernels

FloatArray = NDArray[np.float64]


def discretise(Ts: float, jerk_psd: float) -> tuple[FloatArray, FloatArray]:
    """(A, Q) of the 4-state jerk model at period Ts [s] with jerk-rate density σ² (Eq. 23, 27).

    Van Loan (1978): expm([[-F, G W Gᵀ], [0, Fᵀ]] Ts) = [[·, A⁻¹ Q], [0, Aᵀ]].
    """
    F = np.diag(np.ones(3), 1)
    GWG = np.zeros((4, 4))
    GWG[3, 3] = jerk_psd
    block = np.zeros((8, 8))
    block[:4, :4] = -F
    block[:4, 4:] = GWG
    block[4:, 4:] = F.T
    E = scipy.linalg.expm(block * Ts)
    A = E[4:, 4:].T
    Q = A @ E[:4, 4:]
    return A, 0.5 * (Q + Q.T)


def backshift(d: float) -> FloatArray:
    """Φ(-d) = expm(-F d) of the 4-state jerk model (F the integrator chain, nilpotent, so the
    series ends): the state d [s] earlier under the model's own assumption of a constant
    jerk over d, x(t - d) = Φ(-d) x(t)."""
    return np.array(
        [
            [1.0, -d, d * d / 2.0, -(d**3) / 6.0],
            [0.0, 1.0, -d, d * d / 2.0],
            [0.0, 0.0, 1.0, -d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def delay_groups(delays: FloatArray) -> tuple[FloatArray, NDArray[np.int64]]:
    """The distinct delays [s] of the sensors as Φ = :func:`backshift` (G, 4, 4) (G ≥ 1: the
    identity when there are no sensors) and each sensor's group (k,)."""
    d = np.round(np.asarray(delays, dtype=float).reshape(-1), 12)
    unique, group = np.unique(d, return_inverse=True)
    if len(unique) == 0:
        unique = np.zeros(1)
    return np.array([backshift(float(v)) for v in unique]), group.astype(np.int64)


class JointEKFBank:
    """n four-state EKFs (one per joint) with m measurements each.

    Args:
        Ts: sample period [s].
        jerk_psd: σ² per joint (n,) [rad²/s⁷].
        R: measurement noise variances per joint and entry (n, m) (diagonal R, Eq. 26).
        x0: initial states (n, 4); P0: initial covariances (n, 4, 4).
    """

    def __init__(
        self, Ts: float, jerk_psd: FloatArray, R: FloatArray, x0: FloatArray, P0: FloatArray
    ):
        n, m = R.shape
        self.n, self.m = n, m
        mats = [discretise(Ts, float(s)) for s in np.broadcast_to(jerk_psd, (n,))]
        self.A = np.array([a for a, _ in mats])
        self.Q = np.array([q for _, q in mats])
        self.R = np.asarray(R, float)
        self.x = np.array(x0, float).reshape(n, 4)
        self.P = np.array(P0, float).reshape(n, 4, 4)
        # diagnostics of the last update
        self.nis = np.zeros(n)  # νᵀ S⁻¹ ν over the entries used (χ² with n_used dof)
        self.n_used = np.zeros(n, dtype=np.int64)  # measurement entries used per joint
        self._x_post = np.zeros((n, 4))
        self._P_post = np.zeros((n, 4, 4))

    def predict(self) -> None:
        """x⁻ = A x, P⁻ = A P Aᵀ + Q (Eq. 22), in place."""
        kernels.ekf_predict(self.A, self.Q, self.x, self.P)

    def correction(
        self, z: FloatArray, h: FloatArray, H: FloatArray, used: NDArray[np.bool_]
    ) -> tuple[FloatArray, FloatArray]:
        """Posterior (x, P) from the current prior, without committing it.

        Args:
            z: measurements (n, m); h: predictions h(x⁻) (n, m); H: Jacobians (n, m, 4);
            used: which entries take part (n, m). Masked entries may hold anything
            (NaN included): they are left out.

        Returns views of internal buffers, overwritten by the next call.
        """
        kernels.ekf_correct(
            self.x, self.P, z, h, H, used, self.R, self._x_post, self._P_post, self.nis,
            self.n_used,
        )  # fmt: skip
        return self._x_post, self._P_post

    def tick(
        self,
        sweeps: int,
        tree: tuple[object, ...],
        geometry: tuple[object, ...],
        acc: FloatArray,
        z: FloatArray,
        used: NDArray[np.bool_],
        h: FloatArray,
        H: FloatArray,
    ) -> bool:
        """Prediction, ``sweeps`` corrections with the offsets recomputed from the latest
        states, and the commit of a finite posterior, in one compiled call
        (:func:`~sea_multilink.estimation.kernels.bank_tick`: its arguments ``tree``,
        ``geometry``; acc (n_sensors, 3) [m/s²] this tick's readings; z, used, h, H as in
        :meth:`correction`). Returns False (the prior kept) when the posterior had a
        non-finite entry."""
        committed = kernels.bank_tick(
            self.A, self.Q, self.x, self.P, sweeps, tree, geometry, acc, z, used, self.R, h,
            H, self._x_post, self._P_post, self.nis, self.n_used,
        )  # fmt: skip
        return bool(committed)

    def commit(self, x: FloatArray, P: FloatArray) -> None:
        """Accept a posterior from :meth:`correction`."""
        self.x[:] = x
        self.P[:] = P
