"""Spring stiffness from static samples of torque against deflection (Eq. 3, Figure 3).

Hooke's law τ_sp = K (θ - q) is fitted per joint by least squares. The torque of a static
sample is the motor torque τ_m [N·m] (the current-based signal, averaged over the window),
and at rest τ_m = τ_sp + F with F the motor's static friction: a motor position loop that
comes to rest stops where the friction holds it, at F ≈ ±f_c with the sign of the motion
that brought it there. The fit therefore has a hysteresis term::

    τ_i = K δ_i + h s_i (+ c),   δ_i = mean(θ - q) [rad],  s_i = ±1 direction of approach

solved by linear least squares, with se(K̂) from σ̂² (AᵀA)⁻¹, σ̂² = Σ r_i² / (N - p). With
samples reached from both directions (the stiffness scenario visits every pose going up and
going down, :func:`sea_multilink.experiments.identification_runs.stiffness_steps`) h and K
separate; h̃ ≈ f_c is a by-product. ``hysteresis=False`` fits τ = K δ (+ c) alone, for a
torque that has no friction in it (a torque sensor at the link).

Static samples come from :func:`static_samples`: the log is cut into windows of
``window_s``; a window counts as static when the offline-smoothed link and motor speeds of
every joint stay below ``max_speed``; its direction is the sign of the joint's motor motion
in the last window that was not static (windows after a motion of other joints alone are
left out).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import IdentificationError
from sea_multilink.estimation.differentiation import offline_smooth
from sea_multilink.log import SeaLog

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class StiffnessFit:
    """Hooke's-law fit of one joint.

    Attributes:
        joint: joint name. K: stiffness [N·m/rad]. std_error: se of K [N·m/rad].
        hysteresis: h, the friction held at rest [N·m] (0 when not fitted).
        offset: torque offset c [N·m] (0 when not fitted). rms_residual: [N·m].
        n_samples: static samples used. deflection, torque, direction: the samples.
    """

    joint: str
    K: float
    std_error: float
    hysteresis: float
    offset: float
    rms_residual: float
    n_samples: int
    deflection: FloatArray
    torque: FloatArray
    direction: FloatArray


def fit_stiffness(
    deflection: FloatArray,
    torque: FloatArray,
    direction: FloatArray | None = None,
    *,
    joint: str = "joint",
    with_offset: bool = False,
    min_torque_span: float = 0.5,
) -> StiffnessFit:
    """Least-squares K from static samples δ = θ - q [rad], τ [N·m] (Eq. 3), with the
    hysteresis term h·s when ``direction`` s (±1 per sample) is given.

    Raises:
        IdentificationError: too few samples, torques spanning less than
            ``min_torque_span`` [N·m] (the slope is then undetermined), or all samples
            approached from one side while a hysteresis is fitted.
    """
    d = np.asarray(deflection, float).ravel()
    tau = np.asarray(torque, float).ravel()
    s = np.zeros_like(d) if direction is None else np.asarray(direction, float).ravel()
    ok = np.isfinite(d) & np.isfinite(tau) & np.isfinite(s)
    d, tau, s = d[ok], tau[ok], s[ok]
    p = 1 + (direction is not None) + with_offset
    if len(d) < p + 2:
        raise IdentificationError(
            f"stiffness of '{joint}': {len(d)} static samples (windows at rest after a motion "
            f"of this joint); at least {p + 2} are needed: hold the link at more torques, "
            "reached from both directions (a joint gravity does not load, such as a vertical "
            "axis, needs an external load)"
        )
    span = float(tau.max() - tau.min()) if len(tau) else 0.0
    defl_span = float(d.max() - d.min()) if len(d) else 0.0
    if direction is not None:
        up, down = tau[s > 0], tau[s < 0]
        if up.size == 0 or down.size == 0:
            raise IdentificationError(
                f"stiffness of '{joint}': every static sample was approached from the same "
                "side, so the friction held at rest cannot be told from the spring; visit the "
                "torques going up and going down"
            )
        span = min(span, float(np.ptp(up)), float(np.ptp(down)))
    if span < min_torque_span or defl_span <= 0:
        raise IdentificationError(
            f"stiffness of '{joint}': the static torques span {span:.3g} N·m (< "
            f"{min_torque_span} N·m): K is undetermined. Load the joint with torques of "
            "different sizes and directions (gravity cannot load a joint whose axis is "
            "vertical: use an external load or a torque sensor)"
        )
    cols = [d]
    if direction is not None:
        cols.append(s)
    if with_offset:
        cols.append(np.ones_like(d))
    A = np.column_stack(cols)
    beta, *_ = np.linalg.lstsq(A, tau, rcond=None)
    r = tau - A @ beta
    sigma2 = float(r @ r) / max(len(d) - p, 1)
    cov = sigma2 * np.linalg.inv(A.T @ A)
    return StiffnessFit(
        joint=joint,
        K=float(beta[0]),
        std_error=float(np.sqrt(cov[0, 0])),
        hysteresis=float(beta[1]) if direction is not None else 0.0,
        offset=float(beta[-1]) if with_offset else 0.0,
        rms_residual=float(np.sqrt(np.mean(r**2))),
        n_samples=len(d),
        deflection=d,
        torque=tau,
        direction=s,
    )


def static_samples(
    log: SeaLog,
    joint: int,
    *,
    window_s: float = 0.4,
    max_speed: float = 0.01,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Mean deflection θ - q [rad], mean τ_m [N·m] and approach direction (±1) of every
    static window of ``joint`` (see the module docstring)."""
    Ts = log.Ts
    _, dq, _ = offline_smooth(log.q, Ts)
    _, dth, _ = offline_smooth(log.theta, Ts)
    w = max(round(window_s / Ts), 2)
    defl, tau, direction = [], [], []
    last = 0.0
    for s in range(0, log.n_ticks - w + 1, w):
        sl = slice(s, s + w)
        moving = max(np.max(np.abs(dq[sl])), np.max(np.abs(dth[sl]))) > max_speed
        if moving:
            step = log.theta[s + w - 1, joint] - log.theta[s, joint]
            # direction of this joint's motion; 0 (sample left out) when other joints moved
            # and this one did not: their load change may have slipped its motor either way
            last = float(np.sign(step)) if abs(step) > 10 * max_speed * window_s else 0.0
            continue
        if last == 0.0:
            continue
        defl.append(float(np.mean(log.theta[sl, joint] - log.q[sl, joint])))
        tau.append(float(np.mean(log.tau_m[sl, joint])))
        direction.append(last)
    return np.array(defl), np.array(tau), np.array(direction)


def identify_stiffness(
    log: SeaLog,
    joint: int,
    *,
    window_s: float = 0.4,
    max_speed: float = 0.01,
    hysteresis: bool = True,
    min_torque_span: float = 0.5,
) -> StiffnessFit:
    """:func:`static_samples` then :func:`fit_stiffness` for one joint of a log."""
    d, tau, s = static_samples(log, joint, window_s=window_s, max_speed=max_speed)
    return fit_stiffness(
        d,
        tau,
        s if hysteresis else None,
        joint=log.joint_names[joint],
        min_torque_span=min_torque_span,
    )
