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

Static samples of joint j come from :func:`static_samples`: the log is cut into windows of
``window_s``; a window counts as static for joint j when the offline-smoothed link and motor
speeds *of joint j* stay below ``max_speed``; the other links may ring or move slowly (their
coupling changes joint j's load, which its spring deflection shows: τ_m = K δ + F holds
whatever loads the link). Requiring every joint at rest at once found no window at all on
the UR5, whose lightly damped links keep ringing. A window's direction is the sign of joint
j's motor motion in its last window that was not static. Windows after another joint's
motor moved (by more than 10 ``max_speed`` ``window_s``) while joint j rested are left out:
its load changed under a stuck motor, whose friction then holds anything in [-f_c, f_c]; so
is the window just before a motion of joint j (its onset: the torque rising against the static
friction before the motor breaks away).

A joint the holds do not load raises :class:`IdentificationError`; :func:`unloaded_reason`
says why from the model: a vertical axis, or a gravity torque too small (a light link).
The dynamic fit of :mod:`.motor_dynamics` identifies K without holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.errors import IdentificationError
from sea_multilink.estimation.differentiation import offline_smooth
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot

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
            "reached from both directions"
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
        which = (
            " (the smaller of the spans of the samples approached going up and going down: "
            "each side is fitted with its own friction offset)"
            if direction is not None
            else ""
        )
        raise IdentificationError(
            f"stiffness of '{joint}': the measured spring torques at rest span {span:.3g} N·m"
            f"{which} (< {min_torque_span} N·m): K is undetermined. Load the joint with torques "
            "of different sizes and directions"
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


@dataclass(frozen=True)
class StaticSamples:
    """Static windows of one joint: mean deflection θ - q [rad], mean τ_m [N·m], approach
    direction (±1), start time [s], (m,) each, and the mean pose of every joint [rad], (m, n)."""

    deflection: FloatArray
    torque: FloatArray
    direction: FloatArray
    t: FloatArray
    q: FloatArray


def static_samples(
    log: SeaLog,
    joint: int,
    *,
    window_s: float = 0.4,
    max_speed: float = 0.01,
    others_max_speed: float = 0.1,
) -> StaticSamples:
    """The static windows of ``joint`` (see the module docstring): its link and motor
    slower than ``max_speed`` [rad/s], the other joints slower than ``others_max_speed``."""
    Ts = log.Ts
    _, dq_all, _ = offline_smooth(log.q, Ts)
    _, dth_all, _ = offline_smooth(log.theta, Ts)
    dq, dth = dq_all[:, joint], dth_all[:, joint]
    speed_others = np.maximum(np.abs(dq_all), np.abs(dth_all))
    speed_others[:, joint] = 0.0
    w = max(round(window_s / Ts), 2)
    others = np.arange(log.q.shape[1]) != joint
    moved = 10 * max_speed * window_s  # [rad] a step that is a motion, not a slip or a ring
    defl: list[float] = []
    tau: list[float] = []
    direction: list[float] = []
    t0: list[float] = []
    pose: list[FloatArray] = []
    last = 0.0
    last_start = -1  # the first tick of the last window kept
    ref: FloatArray | None = None  # the other motors' angles at this joint's first rest
    # a window with an empty cell (NaN, smoothed over its neighbours) cannot show a rest: left
    # out, and the direction forgotten (a motion may hide in the gap)
    known = np.all(np.isfinite(speed_others), axis=1) & np.isfinite(dq) & np.isfinite(dth)
    known &= np.all(np.isfinite(log.q), axis=1) & np.all(np.isfinite(log.theta), axis=1)
    known &= np.isfinite(log.tau_m[:, joint])
    for s in range(0, log.n_ticks - w + 1, w):
        sl = slice(s, s + w)
        if not known[sl].all():
            last, ref = 0.0, None
            continue
        if max(np.max(np.abs(dq[sl])), np.max(np.abs(dth[sl]))) > max_speed:
            if t0 and last_start == s - w:
                # the window just before a motion may hold its onset: the motor's torque rising
                # against its static friction before it breaks away (F then anywhere in
                # [-f_c, f_c], not ±f_c): the xArm7's joint 5 had one 0.073 N·m off the fit
                for lst in (defl, tau, direction, t0, pose):
                    lst.pop()
                last_start = -1
            step = log.theta[s + w - 1, joint] - log.theta[s, joint]
            # direction of this joint's motion; 0 (sample left out) for a slip too small to
            # say from which side the friction holds it
            last = float(np.sign(step)) if abs(step) > moved else 0.0
            ref = None
            continue
        if last == 0.0:
            continue
        th_others = np.mean(log.theta[sl][:, others], axis=0)
        if ref is None:
            ref = th_others
        if np.max(speed_others[sl]) > others_max_speed or np.any(np.abs(th_others - ref) > moved):
            # another joint moved while this one rested: its load changed under a stuck
            # motor, whose friction then holds anything in [-f_c, f_c], not ±f_c
            last = 0.0
            continue
        last_start = s
        defl.append(float(np.mean(log.theta[sl, joint] - log.q[sl, joint])))
        tau.append(float(np.mean(log.tau_m[sl, joint])))
        direction.append(last)
        t0.append(float(log.t[s]))
        pose.append(np.mean(log.q[sl], axis=0))
    q = np.array(pose) if pose else np.zeros((0, log.q.shape[1]))
    return StaticSamples(np.array(defl), np.array(tau), np.array(direction), np.array(t0), q)


def unloaded_reason(
    robot: SeaRobot, samples: StaticSamples, joint: int, *, min_torque_span: float = 0.5
) -> str:
    """Why the holds of ``samples`` do not determine joint ``joint``'s K, from the model: no
    static window, a vertical axis at every hold, fewer than 4 static windows, or a gravity
    torque spanning less than ``min_torque_span`` [N·m] (the light link, or a centre of mass
    near the axis)."""
    name = robot.joint_names[joint]
    if len(samples.q) == 0:
        return (
            f"'{name}' never came to rest after a motion of its own (link and motor slower "
            "than the window's speed limit): no static window"
        )
    g = np.asarray(robot.config.gravity, float)
    g_hat = g / (np.linalg.norm(g) or 1.0)
    jid = robot.model.getJointId(name)
    data = robot.new_data()
    cos, tau_g = [], []
    for qk in samples.q:
        pin.forwardKinematics(robot.model, data, qk)
        R = data.oMi[jid].rotation
        cos.append(abs(float(g_hat @ (R @ robot.joint_axis(joint)))))
        tau_g.append(float(robot.gravity_torque(qk)[joint]))
    span = float(np.ptp(tau_g))
    # the most gravity can load the joint anywhere within the limits (seeded poses): whether
    # holds elsewhere (upstream joints tilting its axis) could determine K at all
    rng = np.random.default_rng(0)
    lo = np.maximum(robot.q_lower, -np.pi)
    hi = np.minimum(robot.q_upper, np.pi)
    reach = max(
        abs(float(robot.gravity_torque(lo + (hi - lo) * rng.random(robot.n))[joint]))
        for _ in range(256)
    )
    reach = reach if reach > 1e-9 else 0.0  # rounding of a torque that is zero (1e-15)
    anywhere = (
        f"; within its limits gravity loads it by {reach:.2g} N·m at most (256 poses), so no "
        "hold can: K comes from the dynamic data or a torque applied at the link"
        if 2 * reach < min_torque_span
        else f"; within its limits gravity loads it by up to {reach:.3g} N·m: holds at other "
        "poses can determine K (the stiffness run of `excite --simulate-stiffness` tilts the "
        "joints upstream for a joint its home sweep does not load, to a tilt whose moves are "
        "clear of collisions)"
    )
    if min(cos) > 0.999:
        return f"the axis of '{name}' is vertical at every hold: gravity cannot load it" + anywhere
    if len(samples.q) < 4:
        return (
            f"'{name}' came to rest after a motion of its own in only {len(samples.q)} "
            "window(s) (its link keeps ringing in the holds): too few to fit K"
        )
    if span < min_torque_span:
        return (
            f"gravity loads '{name}' by only {span:.3g} N·m over the holds (the model's gravity "
            f"torque at the holds spans "
            f"{min(tau_g):+.3g} to {max(tau_g):+.3g} N·m; a span of {min_torque_span} N·m is "
            "needed): the link is light or its centre of mass is near the axis" + anywhere
        )
    return (
        f"{len(samples.q)} static windows of '{name}' with gravity torques spanning "
        f"{span:.3g} N·m, but the fit failed"
    )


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
    sm = static_samples(log, joint, window_s=window_s, max_speed=max_speed)
    return fit_stiffness(
        sm.deflection,
        sm.torque,
        sm.direction if hysteresis else None,
        joint=log.joint_names[joint],
        min_torque_span=min_torque_span,
    )
