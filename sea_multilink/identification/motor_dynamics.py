"""Motor-side dynamics per joint (Eq. 5, 7, 8), identified apart from the link side, and
the spring stiffness K from the same dynamic data.

    [θ̈, θ̇, sign θ̇] [J_m, f_v, f_c]ᵀ = τ_m - τ_sp,   τ_sp = K (θ - q)

or, with ``stiffness=True``, K as a fourth unknown (Eq. 3 in Eq. 7, linear in K)::

    [θ̈, θ̇, sign θ̇, θ - q] [J_m, f_v, f_c, K]ᵀ = τ_m

The motor torque τ_m is measured, so this fixes K absolutely (the link side alone cannot:
K (θ - q) = Y π is homogeneous in (K, π)). It needs neither rest nor gravity: any motion that
deflects the spring differently from what J_m θ̈ + f_v θ̇ explains determines it, e.g. a
vertical base joint's inertial torque, which static holds cannot load (issue 11, part 6;
on arm3's vertical yaw joint K comes out 0.1 % off from a 12 s excitation). The scale of K
is that of the τ_m signal (a wrong torque constant scales K alike, as it does the static
fit's).

θ is the motor encoder reflected to the link side (quantised), θ̇ and θ̈ come from the same
zero-phase filtering and differentiation as the link side (:mod:`.states`), and τ_m is the
logged motor torque (the applied torque plus the current-sensing noise), filtered alike.
Since the measured side carries the *filtered* friction step f_c sign(θ̇), the Coulomb
column is the same filter applied to sign(θ̇) (so both sides see the step smoothed alike).

Coulomb friction is set-valued at zero speed (stiction: anything in [-f_c, f_c]), so
samples with |θ̇| < ``min_speed`` [rad/s] (default 0.05) are left out: there the model's
sign(θ̇) says nothing about the friction. So are the samples within a *stick margin* of
such a slow tick (:func:`sliding_samples`; default :data:`STICK_TOL`: the filter's settling
time to 1 %, 0.19 s at 10 Hz): the zero-phase filter spreads the stuck motor's friction
(whatever the spring and the drive load it with, not f_c sign θ̇) over its impulse
response, into the filtered τ_m - τ_sp of the sliding samples around it, while the Coulomb
column carries the filtered sign. Without the margin, the ASR two-DOF as ``init``
configures it (motors stuck 8 % and 11 % of a 12 s excitation, f_c = 0.6 N·m) gave
J_m 46 % and 25 % low and J2's f_v 54 % high, 3-5 standard errors off; with it, within
2.5 % and about 1 standard error (10 noise seeds, docs/identification.md, "Stuck
motors"). The numbers left out are reported.

The fit is bounded least squares (J_m > 0, f_v >= 0, f_c >= 0; :mod:`.lsq`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import IdentificationError
from sea_multilink.identification import edges
from sea_multilink.identification.lsq import (
    DEFAULT_MAX_COND,
    DEFAULT_MAX_REL_SE,
    LinearFit,
    bounded_fit,
)
from sea_multilink.identification.states import DEFAULT_ORDER, IdStates

FloatArray = NDArray[np.float64]

MOTOR_PARAMS = ("J_m", "f_v", "f_c")
MOTOR_PARAMS_K = (*MOTOR_PARAMS, "K")
DEFAULT_MIN_SPEED = 0.05
#: What is left of a stuck stretch's friction in the filtered torque at the stick margin: the
#: margin is the filter's settling time to this tolerance (:func:`edges.settling_time`).
STICK_TOL = 1e-2


@dataclass(frozen=True)
class MotorFit:
    """Motor-side fit of one joint: the linear fit (with "K" last when it was fitted) and the
    samples left out: n_excluded_slow slower than ``min_speed``, n_near_slow faster but
    within ``stick_margin_s`` [s] of a slower tick (:func:`sliding_samples`)."""

    joint: str
    fit: LinearFit
    n_excluded_slow: int
    n_near_slow: int = 0
    stick_margin_s: float = 0.0


def stick_margin(cutoff: float) -> float:
    """The default stick margin [s] at the filter's ``cutoff`` [Hz]: its settling time to
    :data:`STICK_TOL` (0.19 s at 10 Hz)."""
    return edges.settling_time(cutoff, DEFAULT_ORDER, STICK_TOL)


def sliding_samples(
    states: IdStates, j: int, min_speed: float, margin_s: float | None = None
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(slow, near) masks over the rows of ``states`` for joint j: slow, |θ̇| < ``min_speed``
    [rad/s]; near, not slow but within ``margin_s`` [s] (default :func:`stick_margin`) of a
    slow tick of the *log* (``IdStates.dtheta_log``: a tick left out as an edge counts too).
    The motor side uses the rows that are neither (see the module docstring). NaN speeds
    are neither slow nor near."""
    if margin_s is None:
        margin_s = stick_margin(states.cutoff)
    speed = np.abs(states.dtheta[:, j])
    slow = speed < min_speed  # NaN compares False
    t_slow = states.t_log[np.abs(states.dtheta_log[:, j]) < min_speed]
    if len(t_slow) == 0 or margin_s <= 0:
        return slow, np.zeros_like(slow)
    k = np.searchsorted(t_slow, states.t)  # the slow ticks either side of each row
    before = t_slow[np.maximum(k - 1, 0)]
    after = t_slow[np.minimum(k, len(t_slow) - 1)]
    gap = np.minimum(np.abs(states.t - before), np.abs(after - states.t))
    near = ~slow & np.isfinite(speed) & (gap <= margin_s + 1e-9)
    return slow, near


def motor_regressor(states: IdStates, j: int) -> FloatArray:
    """[θ̈, θ̇, filtered sign θ̇] of joint j, (N, 3)."""
    return np.column_stack([states.ddtheta[:, j], states.dtheta[:, j], states.sgn_dtheta[:, j]])


def fit_motor(
    states: IdStates,
    K: FloatArray,
    j: int,
    *,
    joint: str,
    Ts: float,
    stiffness: bool = False,
    min_speed: float = DEFAULT_MIN_SPEED,
    stick_margin_s: float | None = None,
    max_cond: float = DEFAULT_MAX_COND,
    max_rel_se: float = DEFAULT_MAX_REL_SE,
) -> MotorFit:
    """(J_m [kg·m²], f_v [N·m·s/rad], f_c [N·m]) of joint j (Eq. 7), and K [N·m/rad] when
    ``stiffness`` (else τ_sp uses ``K[j]``). The rows used: :func:`sliding_samples` with
    ``min_speed`` [rad/s] and ``stick_margin_s`` [s] (None: :func:`stick_margin`).

    Raises:
        IdentificationError: too little excitation (:mod:`.lsq`).
    """
    psi = motor_regressor(states, j)
    if stiffness:
        psi = np.column_stack([psi, states.theta[:, j] - states.q[:, j]])
        y = states.tau_m[:, j]
    else:
        y = states.tau_m[:, j] - states.tau_sp(K)[:, j]
    # rows where joint j's θ or τ_m is left out (an empty cell near, ``n_left_out_joint``) are NaN
    known = np.isfinite(y) & np.all(np.isfinite(psi), axis=1)
    if not known.any():
        raise IdentificationError(
            f"motor side of '{joint}': none of the {len(y)} usable ticks has its θ and τ_m: "
            "every one is an empty theta or tau_m cell or within the filter's settling time "
            f"({states.edge_s:.2f} s) of one"
        )
    margin = stick_margin(states.cutoff) if stick_margin_s is None else stick_margin_s
    slow, near = sliding_samples(states, j, min_speed, margin)
    fast = known & ~slow & ~near
    n_slow, n_near = int(np.count_nonzero(known & slow)), int(np.count_nonzero(known & near))
    names = MOTOR_PARAMS_K if stiffness else MOTOR_PARAMS
    fit = bounded_fit(
        psi[fast],
        y[fast],
        names,
        lower=[0.0] * len(names),
        what=(
            f"motor side of '{joint}' (Eq. 7{' with K' if stiffness else ''}; of "
            f"{np.count_nonzero(known)} ticks {n_slow} slower than {min_speed:g} rad/s and "
            f"{n_near} within the stick margin {margin:.2g} s of one left out)"
        ),
        max_cond=max_cond,
        max_rel_se=max_rel_se,
        samples_per_independent=1.0 / (2.0 * states.cutoff * Ts),
    )
    return MotorFit(joint, fit, n_slow, n_near, float(margin))


def predict_motor_torque(states: IdStates, K: FloatArray, j: int, beta: FloatArray) -> FloatArray:
    """Predicted τ_m = J_m θ̈ + f_v θ̇ + f_c sign θ̇ + τ_sp of joint j [N·m], (N,), with
    beta = (J_m, f_v, f_c) (a fourth entry, a fitted K, is ignored: ``K[j]`` is used)."""
    b = np.asarray(beta, float)[:3]
    return motor_regressor(states, j) @ b + states.tau_sp(K)[:, j]
