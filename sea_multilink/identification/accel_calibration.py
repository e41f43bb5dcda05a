"""Accelerometer mount and bias calibration (section 3.3, Eq. 10-17), with identifiability.

From a run in which one joint i moves and the others hold still, the sensor on the link
that joint i carries is calibrated by nonlinear least squares
(``scipy.optimize.least_squares``) of the measurement model of
:mod:`sea_multilink.estimation.accel_model` (the paper's Eq. 13-17 in general form)::

    h = R0ᵀ R_u(q)ᵀ (a_P + ω̇ × p + ω × (ω × p)) + b,   p = R_u(q) p0

In the joint's rotating frame this is h = R0ᵀ (A + L p0) + b, with A = R_uᵀ a_P,
L = [ω̇']× + [ω']×², ω' = R_uᵀ ω, ω̇' = R_uᵀ ω̇: linear in p0 and b. q, q̇, q̈ of every joint
come from offline zero-phase filtering and differentiation of the encoders (default: the
10 Hz Butterworth of :mod:`.states`, applied to the accelerometer readings too, so both sides
of the residual are filtered alike; ``cutoff=None``: the Savitzky–Golay
:func:`sea_multilink.estimation.differentiation.offline_smooth` of the encoders alone, which
leaves a 1 mm bias on the rig's r_S from the mismatch of its q̈ with the unfiltered readings).
The parent frame's motion (ω_P, ω̇_P, a_P) comes from Pinocchio-equivalent kinematics of the
other joints (:class:`~sea_multilink.estimation.offsets.OffsetPropagator`, "model" mode; it
is gravity alone when they hold still). The sensor's own first-order low-pass (its
bandwidth) and latency are applied to the prediction (both are linear, so they act on A and
L), so the residual compares like with like.

Parameters:

- ``mode="dh"`` (the paper's seven): θ_S [rad], d_S [m], r_S [m], α_S [rad] of Eq. 10-12
  (relative to the link's joint-axis frame) and the bias b [m/s²] (3).
- ``mode="pose"`` (any mount): the position p0 [m] (3), a rotation vector δφ [rad] (3)
  with R0 = R0_prior exp([δφ]×), and b (3).

Identifiability: at the solution the residual Jacobian J (columns scaled by 1 cm, 1° and
0.01 m/s²) is decomposed by SVD. Directions with σ_k < ``rank_tol`` σ_max, or whose
standard error exceeds ``max_se`` (scaled units), are *unobservable*: the estimate keeps the
prior's value there and reports the direction (and the parameters it is made of) instead of
a number. Standard errors are those of the observable subspace, s² (JᵀJ)⁺ with s² the
residual variance per sample, inflated by 1 / (2 cutoff Ts) for the filtered residuals'
correlation.

The paper's case: with the joint axis fixed in space (only that joint moves), the sensor's
position along the axis (d_S) enters neither ω × p nor ω̇ × p, nor gravity: its column is
exactly zero, so d_S is unobservable from such a run, whatever the axis' direction. It
becomes observable only when the joint axis itself rotates during the run (ω_P not
parallel to u: move an upstream joint at the same time); on a single-joint rig it has to be
measured mechanically. The same holds for the component of p0 along u in ``pose`` mode.

Saturated samples (any axis at ±range) and missing ones (NaN: no sample that tick, or a
dropout) are left out and counted; with the zero-phase filter the readings are filtered
through those gaps (linear interpolation) and the samples within 1/cutoff of a saturated
one are left out too (counted as ``extra["n_near_saturation"]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.signal import lfilter
from scipy.spatial.transform import Rotation

from sea_multilink.config import DhMount
from sea_multilink.errors import IdentificationError
from sea_multilink.estimation.accel_model import SensorGeometry
from sea_multilink.estimation.differentiation import DEFAULT_WINDOW_S, offline_smooth
from sea_multilink.estimation.offsets import OffsetPropagator
from sea_multilink.identification.states import DEFAULT_CUTOFF_HZ, zero_phase
from sea_multilink.inputs.gating import saturation_threshold
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot, joint_axis_frame

FloatArray = NDArray[np.float64]

CalibrationMode = Literal["auto", "dh", "pose"]

DH_PARAMS = ("theta_S", "d_S", "r_S", "alpha_S", "b_x", "b_y", "b_z")
POSE_PARAMS = ("p_x", "p_y", "p_z", "phi_x", "phi_y", "phi_z", "b_x", "b_y", "b_z")
_DH_SCALE = np.array([math.radians(1), 0.01, 0.01, math.radians(1), 0.01, 0.01, 0.01])
_POSE_SCALE = np.array([0.01] * 3 + [math.radians(1)] * 3 + [0.01] * 3)


def _skew(v: FloatArray) -> FloatArray:
    """[v]× for rows of v (N, 3) -> (N, 3, 3)."""
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def _lowpass(x: FloatArray, alpha: float) -> FloatArray:
    """y_0 = x_0, y_k = a y_{k-1} + (1 - a) x_k along axis 0 (the sensor's filter)."""
    flat = x.reshape(x.shape[0], -1)
    y, _ = lfilter([1 - alpha], [1, -alpha], flat, axis=0, zi=alpha * flat[:1])
    return np.asarray(y, dtype=np.float64).reshape(x.shape)


@dataclass(frozen=True)
class MountEstimate:
    """Result of one accelerometer's calibration.

    Attributes:
        sensor, joint: names. mode: "dh" or "pose". names: parameter names.
        value: estimate (prior values in unobservable directions). std_error: per parameter
            (NaN where unobservable). observable: per parameter, False when the parameter
            has more than 1 % of its (squared, scaled) weight in an unobservable direction:
            its value would otherwise depend on the prior.
        unobservable: text of each unobservable direction. hint: which motion would help.
        p0 [m], R0: the mount in the joint's child frame; bias [m/s²].
        rms_residual: per axis [m/s²]. n_used, n_saturated, n_missing: sample counts.
        singular_values: of the scaled Jacobian. cond: σ_max / σ_min over observable ones.
    """

    sensor: str
    joint: str
    mode: str
    names: tuple[str, ...]
    value: FloatArray
    std_error: FloatArray
    observable: NDArray[np.bool_]
    unobservable: tuple[str, ...]
    hint: str
    p0: FloatArray
    R0: FloatArray
    bias: FloatArray
    rms_residual: FloatArray
    n_used: int
    n_saturated: int
    n_missing: int
    singular_values: FloatArray
    cond: float
    extra: dict[str, object] = field(default_factory=dict)
    #: measured - model at the solution, per used sample [m/s²], (n_used, 3), at times t [s]
    residuals: FloatArray | None = field(default=None, repr=False)
    residual_t: FloatArray | None = field(default=None, repr=False)

    def as_dict(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, self.value, strict=True)}


def _hint(unobs: list[str]) -> str:
    """Which motion would make the unobservable directions observable."""
    parts = []
    text = " ".join(unobs)
    if "d_S" in text or "p_" in text:
        parts.append(
            "the sensor's position along the joint axis (d_S in the DH form) does not change "
            "its reading while the axis stays fixed in space; it becomes observable only if "
            "the joint axis itself rotates during the run (move an upstream joint at the same "
            "time); on a single-joint rig measure it mechanically"
        )
    if "theta_S" in text or "phi_" in text:
        parts.append(
            "a rotation of the mount about a vertical joint axis is the same as an offset of q "
            "(gravity and the motion look alike from every heading): tilt the axis (an "
            "upstream joint at another angle) or fix the heading mechanically"
        )
    if "b_" in text:
        parts.append(
            "the bias mixes with the sensor's tilt while gravity is constant in the sensor "
            "frame (vertical axis): larger centripetal and tangential accelerations (faster "
            "swings, a sensor further from the axis) or a run with the axis tilted separate them"
        )
    if parts:
        parts.append("the prior (config) values are kept in the unobservable directions")
    return "; ".join(parts)


class _Model:
    """Precomputed, filtered and delayed A (N, 3) and L (N, 3, 3) of one sensor."""

    def __init__(
        self,
        robot: SeaRobot,
        log: SeaLog,
        k: int,
        window_s: float,
        geom: SensorGeometry,
        cutoff: float | None,
    ):
        acc_cfg = robot.config.accelerometers[k]
        j = int(geom.joint[k])
        Ts = log.Ts
        meas = log.acc[:, k, :].copy()
        missing = ~np.all(np.isfinite(meas), axis=1)
        lim = saturation_threshold(robot)[k]  # within SATURATION_MARGIN of the range
        saturated = ~missing & np.any(np.abs(np.nan_to_num(meas)) >= lim, axis=1)
        near = np.zeros_like(saturated)
        if cutoff is None:
            q, dq, ddq = offline_smooth(log.q, Ts, window_s=window_s)
        else:
            q = zero_phase(log.q, Ts, cutoff)
            dq = np.gradient(q, Ts, axis=0)
            ddq = np.gradient(dq, Ts, axis=0)
            good = ~missing & ~saturated
            if np.count_nonzero(good) < 2:
                raise IdentificationError(f"sensor '{acc_cfg.name}' has no samples in the log")
            # filter through the gaps (linear interpolation), then leave the gaps out, and
            # the samples within 1/cutoff of a saturated one (the filter spreads its error)
            idx = np.nonzero(good)[0]
            filled = np.column_stack(
                [np.interp(np.arange(len(meas)), idx, meas[idx, c]) for c in range(3)]
            )
            meas = zero_phase(filled, Ts, cutoff)
            spread = int(np.ceil(1.0 / (cutoff * Ts)))
            near = np.convolve(saturated, np.ones(2 * spread + 1), "same") > 0
            near &= ~missing & ~saturated
        prop = OffsetPropagator(robot, geom, "model")
        N = log.n_ticks
        wP, dwP, aP = np.empty((N, 3)), np.empty((N, 3)), np.empty((N, 3))
        x = np.empty((robot.n, 3))
        for t in range(N):
            x[:, 0], x[:, 1], x[:, 2] = q[t], dq[t], ddq[t]
            prop.update_from_states(x, None)
            wP[t], dwP[t], aP[t] = prop.w_P[j], prop.dw_P[j], prop.a_P[j]
        u = geom.axis[k]
        Ru = Rotation.from_rotvec(q[:, j, None] * u[None, :]).as_matrix()  # (N, 3, 3)
        RuT = np.transpose(Ru, (0, 2, 1))
        w = wP + u[None, :] * dq[:, j, None]
        dw = dwP + u[None, :] * ddq[:, j, None] + np.cross(wP, u) * dq[:, j, None]
        A = np.einsum("nij,nj->ni", RuT, aP)
        W = np.einsum("nij,nj->ni", RuT, w)
        dW = np.einsum("nij,nj->ni", RuT, dw)
        Sw = _skew(W)
        L = _skew(dW) + Sw @ Sw
        alpha = math.exp(-2 * math.pi * acc_cfg.bandwidth * Ts)
        A, L = _lowpass(A, alpha), _lowpass(L, alpha)
        d = int(np.rint(acc_cfg.latency / Ts))
        if d > 0:
            A, L, meas = A[:-d], L[:-d], meas[d:]
            missing, saturated, near = missing[d:], saturated[d:], near[d:]
        use = ~missing & ~saturated & ~near
        self.t = log.t[d:][use]  # times of the samples used [s]
        self.n_missing, self.n_saturated = int(missing.sum()), int(saturated.sum())
        self.n_near_saturation = int(near.sum())
        self.A, self.L, self.y = A[use], L[use], meas[use]
        self.noise = max(acc_cfg.noise, 1e-4)
        self.joint, self.axis = j, u

    def predict(self, p0: FloatArray, R0: FloatArray, b: FloatArray) -> FloatArray:
        a = self.A + self.L @ p0
        return a @ R0 + b  # rows: R0ᵀ a + b


def _dh_to_mount(G: pin.SE3, th: FloatArray) -> tuple[FloatArray, FloatArray]:
    t, d, r, a = th
    R = pin.utils.rotate("z", t) @ pin.utils.rotate("x", a)  # Eq. 11
    p = np.array([r * math.cos(t), r * math.sin(t), d])  # Eq. 12
    X = G * pin.SE3(R, p)
    return np.array(X.translation), np.array(X.rotation)


def _dh_from_mount(G: pin.SE3, p0: FloatArray, R0: FloatArray) -> FloatArray:
    """Best DH parameters for a mount (exact when the mount has the DH form)."""
    X = G.inverse() * pin.SE3(R0, p0)
    p, R = np.array(X.translation), np.array(X.rotation)
    t = math.atan2(p[1], p[0])
    r = math.hypot(p[0], p[1])
    a = math.atan2(R[2, 1], R[2, 2])
    return np.array([t, p[2], r, a])


def _axis_frame(robot: SeaRobot, k: int) -> pin.SE3:
    """G = link placement in the joint frame · joint-axis frame (the DH form's reference)."""
    acc = robot.config.accelerometers[k]
    link = robot.model.frames[robot.model.getFrameId(acc.link)]
    axis_link = link.placement.rotation.T @ robot._axis_of_joint_id(link.parentJoint)
    return pin.SE3(link.placement) * joint_axis_frame(axis_link)


def calibrate_accelerometer(
    robot: SeaRobot,
    log: SeaLog,
    sensor: str,
    *,
    mode: CalibrationMode = "auto",
    window_s: float = DEFAULT_WINDOW_S,
    cutoff: float | None = DEFAULT_CUTOFF_HZ,
    rank_tol: float = 1e-6,
    max_se: float = 0.5,
    prior_weight: float = 1e-6,
) -> MountEstimate:
    """Estimate one accelerometer's mount and bias from a log (see the module docstring).

    Args:
        robot: kinematics, the sensor's specs (noise, range, bandwidth, latency) and the
            prior mount and bias (the config's values: the starting point, kept in the
            unobservable directions).
        log: a run with the sensor's joint moving (and the others still, or moving:
            the model handles both).
        sensor: accelerometer name. mode: "dh" (seven parameters), "pose" (nine), or
            "auto": the form the config's mount is written in.
        cutoff: zero-phase Butterworth cutoff [Hz] applied to the encoders *and* to the
            accelerometer readings (:mod:`.states`; the same filter on both sides of the
            residual), or None for the Savitzky–Golay ``offline_smooth`` of the encoders
            only, with window ``window_s`` [s] (docs/identification.md compares them).
        rank_tol: relative singular value below which a direction is unobservable.
        max_se: a direction whose standard error exceeds this (in the scaled units 1 cm,
            1°, 0.01 m/s²: 0.5 = 5 mm, 0.5°, 0.005 m/s²) is reported as unobservable too
            (the motion determines it too poorly to return a number).
        prior_weight: weight of the pull towards the prior (per scaled parameter,
            relative to one sample); it only matters in the unobservable directions.

    Raises:
        IdentificationError: unknown sensor or mode, or fewer usable samples than 10 x the
            number of parameters.
    """
    if sensor not in robot.sensor_names:
        raise IdentificationError(
            f"no accelerometer '{sensor}' on robot '{robot.config.name}'; its accelerometers "
            f"are {list(robot.sensor_names)}"
        )
    if mode not in ("auto", "dh", "pose"):
        raise IdentificationError(f"mode must be 'auto', 'dh' or 'pose', got {mode!r}")
    k = robot.sensor_names.index(sensor)
    if mode == "auto":
        mode = "dh" if isinstance(robot.config.accelerometers[k].mount, DhMount) else "pose"
    geom = SensorGeometry.from_robot(robot)
    model = _Model(robot, log, k, window_s, geom, cutoff)
    names = DH_PARAMS if mode == "dh" else POSE_PARAMS
    scale = _DH_SCALE if mode == "dh" else _POSE_SCALE
    if len(model.y) < 10 * len(names):
        raise IdentificationError(
            f"calibration of '{sensor}': {len(model.y)} usable samples ({model.n_saturated} "
            f"saturated, {model.n_missing} missing left out); at least {10 * len(names)} needed"
        )
    G = _axis_frame(robot, k)
    p_prior, R_prior, b_prior = geom.p0[k], geom.R0[k], geom.bias[k]
    mount = robot.config.accelerometers[k].mount
    if mode == "dh":
        dh0 = (
            np.array([mount.theta_S, mount.d_S, mount.r_S, mount.alpha_S])
            if isinstance(mount, DhMount)
            else _dh_from_mount(G, p_prior, R_prior)
        )
        x_prior = np.concatenate([dh0, b_prior])
    else:
        x_prior = np.concatenate([p_prior, np.zeros(3), b_prior])

    def mount_of(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        if mode == "dh":
            p0, R0 = _dh_to_mount(G, x[:4])
            return p0, R0, x[4:7]
        return x[:3], R_prior @ Rotation.from_rotvec(x[3:6]).as_matrix(), x[6:9]

    sqrt_n = math.sqrt(len(model.y))

    def resid(z: FloatArray) -> FloatArray:
        x = x_prior + z * scale
        p0, R0, b = mount_of(x)
        r = (model.predict(p0, R0, b) - model.y).ravel() / model.noise
        return np.concatenate([r, prior_weight * sqrt_n * z])

    sol = least_squares(resid, np.zeros(len(names)), method="lm", xtol=1e-12, ftol=1e-12)
    x = x_prior + sol.x * scale
    J = sol.jac[: 3 * len(model.y)]
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    p0, R0, b = mount_of(x)
    r = model.predict(p0, R0, b) - model.y
    s2 = float(np.sum((r / model.noise) ** 2)) / max(r.size - len(names), 1)
    # filtered residuals are correlated: one independent sample per 1 / (2 cutoff) s
    s2 *= 1.0 if cutoff is None else max(1.0, 1.0 / (2.0 * cutoff * log.Ts))
    with np.errstate(divide="ignore"):
        se_dir = np.sqrt(s2) / s
    null = (s < rank_tol * s[0]) | (se_dir > max_se)
    if null.any():  # keep the prior in the null directions: project the step out of them
        z = sol.x - Vt[null].T @ (Vt[null] @ sol.x)
        x = x_prior + z * scale
        p0, R0, b = mount_of(x)
        r = model.predict(p0, R0, b) - model.y
    V_obs = Vt[~null].T
    cov_z = s2 * (V_obs / s[~null] ** 2) @ V_obs.T
    se = np.sqrt(np.maximum(np.diag(cov_z), 0.0)) * scale
    weight_null = np.sum(Vt[null] ** 2, axis=0) if null.any() else np.zeros(len(names))
    # A parameter is reported only when the unobservable directions leave it untouched (under
    # 1 % of its squared weight): otherwise its value would depend on the prior.
    observable = weight_null <= 0.01
    se[~observable] = np.nan
    unobs = []
    for v in Vt[null]:
        order = np.argsort(-np.abs(v))
        unobs.append(" ".join(f"{v[i]:+.2f}·{names[i]}" for i in order if abs(v[i]) >= 0.1))
    hint = _hint(unobs)
    return MountEstimate(
        sensor=sensor,
        joint=robot.joint_names[model.joint],
        mode=mode,
        names=names,
        value=x,
        std_error=se,
        observable=observable,
        unobservable=tuple(unobs),
        hint=hint,
        p0=p0,
        R0=R0,
        bias=np.asarray(b, float),
        rms_residual=np.sqrt(np.mean(r**2, axis=0)),
        n_used=len(model.y),
        n_saturated=model.n_saturated,
        n_missing=model.n_missing,
        extra={"n_near_saturation": model.n_near_saturation},
        singular_values=s,
        cond=float(s[0] / s[~null][-1]) if (~null).any() else float("inf"),
        residuals=-r,
        residual_t=model.t,
    )
