"""Motor-side dynamics per joint (Eq. 5, 7, 8), identified apart from the link side.

    [θ̈, θ̇, sign θ̇] [J_m, f_v, f_c]ᵀ = τ_m - τ_sp,   τ_sp = K (θ - q)

θ is the motor encoder reflected to the link side (quantised), θ̇ and θ̈ come from the same
zero-phase filtering and differentiation as the link side (:mod:`.states`), and τ_m is the
logged motor torque (the applied torque plus the current-sensing noise), filtered alike.
Since the measured side carries the *filtered* friction step f_c sign(θ̇), the Coulomb
column is the same filter applied to sign(θ̇) (so both sides see the step smoothed alike).

Coulomb friction is set-valued at zero speed (stiction: anything in [-f_c, f_c]), so
samples with |θ̇| < ``min_speed`` [rad/s] (default 0.05) are left out: there the model's
sign(θ̇) says nothing about the friction. The number left out is reported.

The fit is bounded least squares (J_m > 0, f_v >= 0, f_c >= 0; :mod:`.lsq`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sea_multilink.identification.lsq import (
    DEFAULT_MAX_COND,
    DEFAULT_MAX_REL_SE,
    LinearFit,
    bounded_fit,
)
from sea_multilink.identification.states import IdStates

FloatArray = NDArray[np.float64]

MOTOR_PARAMS = ("J_m", "f_v", "f_c")
DEFAULT_MIN_SPEED = 0.05


@dataclass(frozen=True)
class MotorFit:
    """Motor-side fit of one joint: the linear fit and the samples left out."""

    joint: str
    fit: LinearFit
    n_excluded_slow: int


def motor_regressor(states: IdStates, j: int, Ts: float) -> FloatArray:
    """[θ̈, θ̇, filtered sign θ̇] of joint j, (N, 3)."""
    return np.column_stack([states.ddtheta[:, j], states.dtheta[:, j], states.sgn_dtheta[:, j]])


def fit_motor(
    states: IdStates,
    K: FloatArray,
    j: int,
    *,
    joint: str,
    Ts: float,
    min_speed: float = DEFAULT_MIN_SPEED,
    max_cond: float = DEFAULT_MAX_COND,
    max_rel_se: float = DEFAULT_MAX_REL_SE,
) -> MotorFit:
    """(J_m [kg·m²], f_v [N·m·s/rad], f_c [N·m]) of joint j (Eq. 7)."""
    psi = motor_regressor(states, j, Ts)
    y = states.tau_m[:, j] - states.tau_sp(K)[:, j]
    fast = np.abs(states.dtheta[:, j]) >= min_speed
    fit = bounded_fit(
        psi[fast],
        y[fast],
        MOTOR_PARAMS,
        lower=[0.0, 0.0, 0.0],
        what=f"motor side of '{joint}' (Eq. 7)",
        max_cond=max_cond,
        max_rel_se=max_rel_se,
        samples_per_independent=1.0 / (2.0 * states.cutoff * Ts),
    )
    return MotorFit(joint, fit, int(np.count_nonzero(~fast)))


def predict_motor_torque(
    states: IdStates, K: FloatArray, j: int, beta: FloatArray, Ts: float
) -> FloatArray:
    """Predicted τ_m = J_m θ̈ + f_v θ̇ + f_c sign θ̇ + τ_sp of joint j [N·m], (N,)."""
    return motor_regressor(states, j, Ts) @ np.asarray(beta, float) + states.tau_sp(K)[:, j]
