"""Resonance-ratio force control with pole placement (section 4.2.1, Figure 9, Eq. 28-30).

Per joint, with the motor an ideal acceleration source (the DOB of ``dob.py``), the loop
commands the motor acceleration

    a = K_P (τ_d - τ_out) - K_D θ̇ - K_q q̇ - K_r τ_sp                        [rad/s²]

with τ_sp = K (θ - q) the spring torque, τ_out the torque on the environment (here the DE
estimate τ̂_ext, Eq. 9) and τ_d the reference (plus the compensation of ``compensation.py``).
K_r τ_sp is the resonance-ratio feedback: it turns the motor into a virtual inertia 1/K_r,
so the motor-side resonance becomes ω_m² = K (1/J_link + K_r). On the free link
J_link q̈ = τ_sp (the environment's reaction being cancelled by the compensation) and with
τ_out = K_env q, the closed loop is

    τ_out / τ_d = K_P K_env ω_l² / (s⁴ + K_D s³ + ω_m² s² + (K_D + K_q) ω_l² s + K_P K_env ω_l²)

with ω_l² = K / J_link: Eq. 28 when K_q = 0 (derivation in docs/control.md). Matching it
to Π (s + p_i) (Eq. 29) gives Eq. 30 for p_i = ω_l:

    K_P = ω_l² / K_env,  K_D = 4 ω_l,  K_r = 5 / J_link,  K_q = 0.

The paper's three gains can place all four poles only at ω_l; for any other location a
fourth gain is needed and the link velocity q̇ (EKF) supplies it: with c_k the coefficients
of Π (s + p_i) in units of ω_l, K_D = c₁ ω_l, K_r = (c₂ - 1) / J_link, K_q = c₃ ω_l - K_D,
K_P = c₄ ω_l² / K_env.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sea_multilink.errors import InputError

FloatArray = NDArray[np.float64]

#: Default closed-loop poles, in units of -ω_link (Eq. 29: all four at -ω_link).
PAPER_POLES = (1.0, 1.0, 1.0, 1.0)

#: Smallest admissible value of four equal poles (units of ω_link): c₂ = 6 p² must exceed 1
#: for K_r = (c₂ - 1) / J_link > 0, so p > 1/√6.
MIN_EQUAL_POLE = 1.0 / np.sqrt(6.0)


@dataclass(frozen=True)
class ResonanceRatioGains:
    """Gains of the loop, per joint (n,).

    Attributes:
        K_P: force gain [rad/(s²·N·m)]. K_D: motor velocity gain [1/s].
        K_r: resonance-ratio (spring torque) gain [1/(kg·m²)]. K_q: link velocity gain [1/s].
        omega_link: sqrt(K / J_link) [rad/s]. K_env: design environment stiffness [N·m/rad].
    """

    K_P: FloatArray
    K_D: FloatArray
    K_r: FloatArray
    K_q: FloatArray
    omega_link: FloatArray
    K_env: FloatArray


def _positive(x: ArrayLike, name: str, n: int | None = None) -> FloatArray:
    a = np.atleast_1d(np.asarray(x, float))
    if n is not None:
        a = np.broadcast_to(a, (n,)).copy()
    if not np.all(np.isfinite(a) & (a > 0)):
        raise InputError(f"{name} must be finite and > 0, got {a.tolist()}")
    return a


def design(
    K: ArrayLike, J_link: ArrayLike, K_env: ArrayLike, poles: ArrayLike = PAPER_POLES
) -> ResonanceRatioGains:
    """Pole placement (Eq. 29-30), vectorised over joints.

    Args:
        K: spring stiffness [N·m/rad], (n,). J_link: link inertia seen by the joint [kg·m²].
        K_env: environment stiffness at the joint [N·m/rad].
        poles: the four closed-loop poles in units of -ω_link (real > 0, or complex pairs
            with positive real part), shared by every joint; default all at 1 (the paper).
    """
    K = _positive(K, "K")
    n = K.size
    J = _positive(J_link, "J_link", n)
    Ke = _positive(K_env, "K_env", n)
    p = np.asarray(poles, complex).ravel()
    if p.size != 4 or not np.all(p.real > 0):
        raise InputError(
            f"poles: give 4 values with positive real part (units of -ω_link), got {p}"
        )
    c = np.poly(-p).real  # s⁴ + c1 s³ + c2 s² + c3 s + c4 in units of ω_l
    wl2 = K / J
    wl = np.sqrt(wl2)
    K_D = c[1] * wl
    K_r = (c[2] - 1.0) * wl2 / K
    if c[2] <= 1.0:
        raise InputError(
            f"poles {p.real.tolist() if not p.imag.any() else p.tolist()} (units of ω_link) "
            f"give K_r = (c₂ - 1)/J_link <= 0 with c₂ = Σ_(i<j) p_i p_j = {c[2]:.4g}: the "
            f"resonance-ratio feedback needs c₂ > 1, i.e. p > 1/√6 = {MIN_EQUAL_POLE:.4f} for "
            "four equal poles"
        )
    K_q = c[3] * wl - K_D
    K_P = c[4] * wl2 / Ke
    return ResonanceRatioGains(K_P, K_D, K_r, K_q, wl, Ke)


def characteristic_polynomial(
    K: float, J_link: float, gains: ResonanceRatioGains, joint: int = 0
) -> FloatArray:
    """Denominator of τ_out/τ_d [s⁴, s³, s², s, 1] of the ideal loop (module docstring)."""
    wl2 = K / J_link
    g = gains
    j = joint
    return np.array(
        [
            1.0,
            g.K_D[j],
            K * (1.0 / J_link + g.K_r[j]),
            (g.K_D[j] + g.K_q[j]) * wl2,
            g.K_P[j] * g.K_env[j] * wl2,
        ]
    )


def acceleration(
    gains: ResonanceRatioGains,
    tau_d: FloatArray,
    tau_out: FloatArray,
    dtheta: FloatArray,
    dq: FloatArray,
    tau_sp: FloatArray,
    out: FloatArray,
) -> FloatArray:
    """Motor acceleration command a [rad/s²] (module docstring), written into ``out``.

    Args: torques [N·m], velocities [rad/s], all (n,).
    """
    np.subtract(tau_d, tau_out, out=out)
    out *= gains.K_P
    out -= gains.K_D * dtheta
    out -= gains.K_q * dq
    out -= gains.K_r * tau_sp
    return out
