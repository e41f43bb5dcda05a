"""Nonlinear link-side disturbance compensation (section 4.2.2, Figures 10-11, Eq. 31-32).

Everything that acts on the link but its own inertia and the inertial coupling is the
disturbance

    τ_dis,j = τ_sp,j - (M(q̂) q̈̂)_j = K (θ - q̂) - J_link q̈̂_j - Σ_{i≠j} M_ji q̈̂_i       [N·m]

(gravity, Coriolis, link friction and the environment's reaction: τ_dis,j = τ̂_ext,j + g_j
+ (C q̇)_j + C_link,j q̇_j, the DE estimate of Eq. 9 plus the model terms that DE removes
but the coupling). On one joint (the paper's rig) the coupling is empty and this is the
paper's τ_dis = K (θ - q) - J q̈ exactly. Why the coupling is left out: the compensation
below can only cancel its static part K_r τ_dis (its s and s² parts would need the other
links' jerk and snap), and that partial cancellation feeds the held joints' elastic ringing,
Σ M_ji q̈_i, into the force joint's motor, which drives the held links back through the same
coupling: on the Z1 with the paper's poles the held wrist grew at +4.9 rad/s (docs/control.md,
"The coupling left out of τ_dis"). The coupling is zero at rest, so the steady state is
unchanged. The force reaction
system of Eq. 32,

    τ_c = F(s) τ_dis,    F(s) = (s² + K_D s + K_r K) / (K_P K),

added to τ_d, cancels τ_dis from the loop of ``resonance_ratio.py`` (K_e of the paper is the
spring stiffness K). In the motor acceleration command it enters as

    K_P τ_c = (s² τ_dis + K_D s τ_dis) / K + K_r τ_dis.

F(s) is improper. Its terms are realised causally, without differentiating a measured
signal:

- K_r τ_dis: τ_dis = K_env q̂ + LPF(τ̂_dis - K_env q̂), the estimate above (EKF's q̂, q̈̂)
  split into the environment model's part, used as is, and the rest (gravity, friction,
  contact offset and stiffness error), low-passed at ``cutoff`` (first order,
  exact ZOH). At low frequency that is the full estimate; above the cutoff it does not
  cancel the loop's resonance-ratio feedback K_r K θ with the θ inside τ̂_dis, which would
  leave the motor mode to the EKF's q̈ (unstable on arm3, docs/control.md);
- s τ_dis ≈ K_env q̇̂ and s² τ_dis ≈ K_env q̈̂: the derivatives of the environment's part
  (the plate's torque K_env (q - q_c), design K_env) with the EKF's q̇ and q̈ (Eq. 22-25).
  The rest of τ_dis (gravity, Coriolis, friction) changes at the speed of the
  links and its derivative terms are left out.

Why not the measured derivatives, s τ_dis = K (θ̇ - q̇) - J q⃛ and s² τ_dis = K (θ̈ - q̈) - J q⁗?
Both contain the motor's own motion: K_D K θ̇ / K cancels the loop's motor damping K_D θ̇
exactly, and θ̈ closes a unit-gain loop on the commanded acceleration, so the motor mode is
then damped only through the EKF's jerk (and q⁗, which it does not estimate). On the rig
that still worked, on arm3's shoulder (ω_m = 127 rad/s) the motor went unstable
(docs/control.md). With exact signals both forms give the same closed loop (Eq. 28).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import InputError

FloatArray = NDArray[np.float64]


def disturbance(
    K: FloatArray,
    J_link: FloatArray,
    K_env: FloatArray,
    theta: FloatArray,
    q: FloatArray,
    dq: FloatArray,
    ddq: FloatArray,
    tau_dis: FloatArray,
    dtau_dis: FloatArray,
    ddtau_dis: FloatArray,
    coupling: FloatArray | None = None,
) -> None:
    """τ_dis [N·m], s τ_dis [N·m/s] and s² τ_dis [N·m/s²] (module docstring) into the three
    output arrays.

    Args: K, K_env [N·m/rad], J_link [kg·m²], θ, q [rad], q̇ [rad/s], q̈ [rad/s²] (EKF);
    coupling: Σ_{i≠j} M_ji q̈_i [N·m] per joint, subtracted (None: one joint, no coupling).
    """
    np.subtract(theta, q, out=tau_dis)
    tau_dis *= K
    tau_dis -= J_link * ddq
    if coupling is not None:
        tau_dis -= coupling
    np.multiply(K_env, dq, out=dtau_dis)
    np.multiply(K_env, ddq, out=ddtau_dis)


def acceleration(
    tau_dis: FloatArray,
    dtau_dis: FloatArray,
    ddtau_dis: FloatArray,
    K: FloatArray,
    K_D: FloatArray,
    K_r: FloatArray,
    out: FloatArray,
) -> FloatArray:
    """K_P τ_c [rad/s²] = (s² τ_dis + K_D s τ_dis) / K + K_r τ_dis (Eq. 32 at the motor's
    acceleration command), written into ``out``."""
    np.multiply(K_D, dtau_dis, out=out)
    out += ddtau_dis
    out /= K
    out += K_r * tau_dis
    return out


class DisturbanceFilter:
    """τ_dis used by the compensation: K_env q̂ + LPF(τ̂_dis - K_env q̂) (module docstring).

    Args:
        cutoff: LPF cutoff [rad/s], scalar or (n,). Ts: control period [s]. n: joints.
    """

    def __init__(self, cutoff: float | FloatArray, Ts: float, n: int):
        wc = np.broadcast_to(np.asarray(cutoff, float), (n,)).copy()
        if not np.all(np.isfinite(wc) & (wc > 0)):
            raise InputError(f"disturbance filter cutoff must be > 0 rad/s, got {wc.tolist()}")
        self.cutoff = wc
        self._beta = np.exp(-wc * Ts)
        self.rest = np.zeros(n)  # low-passed τ̂_dis - K_env q̂ [N·m]
        self._tmp = np.zeros(n)
        self._started = False

    def reset(self) -> None:
        """The next ``step`` starts the filter on its input."""
        self._started = False

    def set_state(self, rest: FloatArray) -> None:
        """Continue from the filter state ``rest`` [N·m] (n,) (a linearisation's operating
        point) instead of starting on the next input."""
        self.rest[:] = rest
        self._started = True

    def step(self, tau_dis: FloatArray, K_env: FloatArray, q: FloatArray) -> FloatArray:
        """Replace ``tau_dis`` [N·m] in place by the filtered split; returns it."""
        tmp = self._tmp
        np.multiply(K_env, q, out=tmp)
        if not self._started:
            np.subtract(tau_dis, tmp, out=self.rest)
            self._started = True
        self.rest *= self._beta
        self.rest += (1.0 - self._beta) * (tau_dis - tmp)
        np.add(tmp, self.rest, out=tau_dis)
        return tau_dis
