"""Accelerometer mount and bias calibration (section 3.3, Eq. 10-17), with identifiability.

From a run in which one joint i moves and the others hold still, the sensor on the link
that joint i carries is calibrated by nonlinear least squares
(``scipy.optimize.least_squares``) of the measurement model of
:mod:`sea_multilink.sensors.accel_model` (the paper's Eq. 13-17 in general form)::

    h = R0ᵀ R_u(q)ᵀ (a_P + ω̇ × p + ω × (ω × p)) + b,   p = R_u(q) p0

It is affine in the mount position, h = R0ᵀ (A + L p0) + b; A and L per sample come from the
model's one implementation (:func:`~sea_multilink.sensors.accel_model.affine_in_mount`),
and so do the Jacobians with respect to p0, the orientation and b
(:func:`~sea_multilink.sensors.accel_model.mount_jacobian`). The model is evaluated on the
encoders' unfiltered states (five-point differences, :func:`.states.wideband_states`) and its
terms A, L then go through the zero-phase filter the readings go through (default: the 10 Hz
Butterworth of :mod:`.states`), so both sides of the residual are the same linear filter of
the same physical signal; the model on *filtered* states is not the filtered model where the
springs ring near the cutoff (the user's iiwa14: 1.4-7.4 x the spec at the true mount,
docs/identification.md). ``cutoff=None``: the Savitzky–Golay
:func:`sea_multilink.estimation.differentiation.offline_smooth` of the encoders alone, which
leaves a 1 mm bias on the rig's r_S from the mismatch of its q̈ with the unfiltered readings).
The parent frame's motion (ω_P, ω̇_P, a_P) comes from Pinocchio-equivalent kinematics of the
other joints (:class:`~sea_multilink.estimation.offsets.OffsetPropagator`, "model" mode; it
is gravity alone when they hold still). The sensor's own low-pass (its ``bandwidth`` and
``filter_order``, the simulator's discretisation: :mod:`sea_multilink.sensors.lowpass`) and
latency are applied to the prediction (both are linear, so they act on A and L), so the
residual compares like with like.

Parameters:

- ``mode="dh"`` (the paper's seven): θ_S [rad], d_S [m], r_S [m], α_S [rad] of Eq. 10-12
  (relative to the link's joint-axis frame) and the bias b [m/s²] (3).
- ``mode="pose"`` (any mount): the position p0 [m] (3), a rotation vector δφ [rad] (3)
  with R0 = R0_prior exp([δφ]×), and b (3).

Fit: a MAP estimate. The residuals (model - readings, normalised, :class:`SensorRecord`) go through
a robust loss (``least_squares(loss="soft_l1")``, f_scale 3 standard deviations), so one bad
stretch cannot move the result; samples beyond 5 standard deviations at the solution are
counted as outliers. The prior is the config's mount and bias with the sensor's
``mount_uncertainty`` (config: position [m], angle [rad], bias [m/s²] per coordinate).

Observability is structural: at the solution the data Jacobian J (columns scaled by the
prior's standard deviations) is decomposed by SVD; a direction is *unobservable* only when its
singular value is numerically zero (σ_k < ``rank_tol`` σ_max): the motion cannot separate it
(d_S on a fixed axis, θ_S about a vertical one). There the prior is all there is; a parameter
with more than 1 % of its weight in such a direction is reported unobservable (no number).
Every other parameter is estimated with its posterior standard error, however large, and a
warning is raised (``MountEstimate.warnings``) when it exceeds ``warn_se`` (in prior standard
deviations: the data barely improve on the prior there).

Fit quality: the residual RMS per axis is compared with what the sensor's spec explains
(:func:`spec_residual`: its noise and quantisation through the same zero-phase filter, and the
encoders' quantisation differentiated twice and carried by the lever arms); the ratio is
``MountEstimate.spec_ratio`` (the ``calibrate`` command refuses a fit above 3 x).

Edges: the samples within the zero-phase filter's settling time of either end of the log, of a
gap in t, of a dropout of the sensor or of a saturated sample are left out and counted
(:mod:`.edges`): a recording that starts or stops in motion rings there.

The paper's case: with the joint axis fixed in space (only that joint moves), the sensor's
position along the axis (d_S) enters neither ω × p nor ω̇ × p, nor gravity: its column is
exactly zero, so d_S is unobservable from such a run, whatever the axis' direction. It
becomes observable only when the joint axis itself rotates during the run (ω_P not
parallel to u: move an upstream joint at the same time); on a single-joint rig it has to be
measured mechanically. The same holds for the component of p0 along u in ``pose`` mode.

Saturated samples (any axis at ±range) and missing ones (NaN: no sample that tick, or a
dropout) are left out and counted; with the zero-phase filter the readings are filtered
through short gaps (linear interpolation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.optimize import brentq, least_squares
from scipy.spatial.transform import Rotation

from sea_multilink.config import DhMount
from sea_multilink.errors import IdentificationError
from sea_multilink.estimation.differentiation import (
    DEFAULT_WINDOW_S,
    offline_smooth,
    savgol_window_length,
)
from sea_multilink.estimation.offsets import OffsetPropagator
from sea_multilink.identification.edges import (
    UsableSamples,
    index_runs,
    interpolate_over,
    runs,
    settling_time,
    spikes_in_log,
    usable_samples,
)
from sea_multilink.identification.states import (
    DEFAULT_CUTOFF_HZ,
    DEFAULT_ORDER,
    wideband_states,
    zero_phase,
    zero_phase_segments,
)
from sea_multilink.inputs.gating import SATURATION_MARGIN, saturation_threshold
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot, joint_axis_frame
from sea_multilink.sensors.accel_model import SensorGeometry, affine_in_mount, mount_jacobian
from sea_multilink.sensors.gyro_model import GyroGeometry, TreeGyroModel
from sea_multilink.sensors.lowpass import (
    DiscreteLowPass,
    discrete_lowpass,
    filter_settled,
    latency_ticks,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

CalibrationMode = Literal["auto", "dh", "pose"]

#: Accuracy targets of a calibration (issue 11): a larger standard error is warned about.
TARGET_POSITION = 0.5e-3  # [m]
TARGET_ANGLE = math.radians(0.05)  # [rad]
TARGET_BIAS = 0.002  # [m/s²]

DH_PARAMS = ("theta_S", "d_S", "r_S", "alpha_S", "b_x", "b_y", "b_z")
POSE_PARAMS = ("p_x", "p_y", "p_z", "phi_x", "phi_y", "phi_z", "b_x", "b_y", "b_z")


@dataclass(frozen=True)
class MountEstimate:
    """Result of one accelerometer's calibration.

    Attributes:
        sensor, joint: names. mode: "dh" or "pose". names: parameter names.
        value: MAP estimate (the prior's values in unobservable directions). std_error:
            posterior standard error per parameter (NaN where unobservable). observable:
            per parameter, False when the parameter has more than 1 % of its (squared,
            scaled) weight in an unobservable direction: its value is the prior's.
        unobservable: text of each unobservable direction. hint: which motion would help.
        p0 [m], R0: the mount in the joint's child frame; bias [m/s²].
        rms_residual: per axis [m/s²]. n_used, n_saturated, n_missing: sample counts.
        singular_values: of the prior-scaled data Jacobian. cond: σ_max / σ_min over the
            observable ones.
        spec_rms: residual RMS per axis the sensor's spec explains [m/s²]
            (:func:`spec_residual`); spec_ratio: rms_residual / spec_rms per axis.
        warnings: weakly determined parameters (large posterior standard errors).
        extra: ``left_out`` (counts by reason, :mod:`.edges`), ``n_outliers`` (samples
            beyond 5 spec standard deviations), ``settle_s``, ``needed_duration_s``: per
            parameter whose standard error is above its target, the length [s] of a
            recording of the same motion that would bring it within (the usable time scaled
            by :func:`information_factor`, plus the edges left out).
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
    spec_rms: float = float("nan")
    spec_ratio: FloatArray = field(default_factory=lambda: np.full(3, np.nan))
    warnings: tuple[str, ...] = ()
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


def _variance_gains(Ts: float, cutoff: float | None, window_s: float) -> tuple[float, float]:
    """Variance gains for white noise of (the reading's filter, the encoders' filter followed by
    two central differences) [1, 1/s⁴]: sums of squared impulse responses."""
    n = 4001
    delta = np.zeros(n)
    delta[n // 2] = 1.0
    if cutoff is None:
        _, _, dd = offline_smooth(delta[:, None], Ts, window_s=window_s)
        return 1.0, float(np.sum(dd**2))
    # the encoders' second difference, then the readings' filter (:class:`SensorRecord`)
    _, _, dd = wideband_states(delta, np.arange(n, dtype=np.float64) * Ts, Ts)
    dd = zero_phase(dd, Ts, cutoff)
    x = zero_phase(delta, Ts, cutoff)
    return float(np.sum(x**2)), float(np.sum(dd**2))


def spec_residual(
    robot: SeaRobot, k: int, Ts: float, cutoff: float | None, window_s: float, q: FloatArray
) -> float:
    """RMS per axis [m/s²] of the residual the sensor's spec explains at the true mount:
    (noise² + resolution²/12) through the readings' filter, plus each joint's encoder
    quantisation (step²/12) differentiated twice and carried by the sensor's lever arm about
    that joint (the frame Jacobian at pose q)."""
    acc = robot.config.accelerometers[k]
    g_acc, g_dd = _variance_gains(Ts, cutoff, window_s)
    var = g_acc * (acc.noise**2 + acc.resolution**2 / 12.0)
    J = robot.frame_jacobian(q, robot.sensor_frame_ids[k])[:3]
    lever = np.linalg.norm(J, axis=0)
    var += float(np.sum((lever * robot.link_encoder_step) ** 2)) / 12.0 * g_dd
    return math.sqrt(var)


def residual_unit(
    robot: SeaRobot, k: int, Ts: float, q: FloatArray, cutoff: float = DEFAULT_CUTOFF_HZ
) -> float:
    """The standard deviation [m/s²] of one *independent* filtered residual of sensor k, the
    unit the fit divides its residuals by: the spec's residual (:func:`spec_residual` at pose
    q) times √(the ticks per independent sample of the zero-phase filter at ``cutoff`` [Hz])."""
    g_acc, _ = _variance_gains(Ts, cutoff, DEFAULT_WINDOW_S)
    return spec_residual(robot, k, Ts, cutoff, DEFAULT_WINDOW_S, q) / math.sqrt(g_acc)


def despiked_encoders(robot: SeaRobot, log: SeaLog) -> tuple[FloatArray, BoolArray]:
    """The link encoders' angles (N, n) [rad] with their spikes (a glitching sample,
    :func:`.edges.find_spikes` at each encoder's step) interpolated through, and the (N,)
    ticks at which any encoder had one (left out of the fits: the sample is a guess)."""
    spike = spikes_in_log(log.t, log.q, log.Ts, noise=0.0, resolution=robot.link_encoder_step)
    return interpolate_over(log.q, spike), spike


@dataclass(frozen=True)
class Readings:
    """One 3-axis sensor's readings prepared for a fit (:meth:`of`): ``filtered`` (N, 3), the
    readings through the zero-phase filter of the encoders' states (:mod:`.states`; the raw
    readings when ``cutoff`` is None), filtered through short gaps, clipped samples and
    spikes by linear interpolation; the (N,) masks ``missing`` (NaN), ``saturated`` and
    ``spike`` (:func:`.edges.find_spikes` on the raw readings, before the filter spreads a
    spike over its settling time); ``per_sample``: ticks per sample of the sensor."""

    t: FloatArray
    Ts: float
    filtered: FloatArray
    missing: BoolArray
    saturated: BoolArray
    spike: BoolArray
    per_sample: int

    @classmethod
    def of(
        cls,
        log: SeaLog,
        raw: FloatArray,
        limit: float,
        *,
        noise: float,
        resolution: float,
        rate: float,
        cutoff: float | None,
        what: str,
    ) -> Readings:
        """``raw`` (N, 3) from ``log``; ``limit``: the magnitude from which an axis counts
        as saturated; noise, resolution, rate [Hz]: the sensor's spec; ``what``: its name
        (for the error).

        Raises:
            IdentificationError: fewer than two usable samples.
        """
        Ts = log.Ts
        meas = np.array(raw, float)
        missing = ~np.all(np.isfinite(meas), axis=1)
        saturated = ~missing & np.any(np.abs(np.nan_to_num(meas)) >= limit, axis=1)
        per_sample = max(1, round(1.0 / (rate * Ts)))  # a longer run missing: a dropout
        spike = spikes_in_log(
            log.t, meas, Ts, noise=noise, resolution=resolution, per_sample=per_sample,
            valid=~saturated,
        )  # fmt: skip
        good = ~missing & ~saturated & ~spike
        if np.count_nonzero(good) < 2:
            raise IdentificationError(f"sensor '{what}' has no usable samples in the log")
        if cutoff is not None:
            # the samples near long gaps and clipping are left out (:meth:`usable`)
            idx = np.nonzero(good)[0]
            filled = np.column_stack(
                [np.interp(np.arange(len(meas)), idx, meas[idx, c]) for c in range(3)]
            )
            meas = zero_phase_segments(filled, log.t, Ts, cutoff)
        return cls(log.t, Ts, meas, missing, saturated, spike, per_sample)

    def usable(
        self, settle_s: float, spike_encoders: BoolArray, empty: BoolArray | None = None
    ) -> UsableSamples:
        """The ticks a filter of settling time ``settle_s`` [s] estimates well
        (:func:`.edges.usable_samples`), the encoders' spikes left out too, and the ticks at
        which the model has no value (``empty``: an empty cell of an encoder it needs) as gaps
        however short."""
        return usable_samples(
            self.t, self.Ts, settle_s, missing=self.missing, saturated=self.saturated,
            spike=self.spike | spike_encoders, max_missing=self.per_sample, empty=empty,
        )  # fmt: skip


def _lowpass_runs(x: FloatArray, lp: DiscreteLowPass) -> FloatArray:
    """:func:`filter_settled` along axis 0 of x (N, ...) over each run of ticks at which x is
    finite (an empty encoder cell leaves the model without a value: the sensor's filter is
    restarted after it, within the settling time the fit leaves out); NaN stays NaN."""
    finite = np.all(np.isfinite(x.reshape(len(x), -1)), axis=1)
    if finite.all():
        return filter_settled(x, lp)
    out = np.full_like(x, np.nan)
    for s in index_runs(finite):
        out[s] = filter_settled(x[s], lp)
    return out


class SensorRecord:
    """One accelerometer's log prepared for its fit: the terms A (N, 3) and L (N, 3, 3) of
    the model h = A + L p0 (in the joint's frame, from the encoders' zero-phase states,
    through the sensor's own filter and latency), the readings y (N, 3) [m/s²] at the times t
    [s] of the samples used (the edges, gaps and saturated stretches left out, :mod:`.edges`;
    ``usable`` counts them), and ``spec``, the residual RMS per axis the sensor's spec
    explains (:func:`spec_residual`). :meth:`predict` evaluates the model at a mount.

    Args:
        robot: the robot (its config's sensor k: rate, bandwidth, filter order, latency).
        log: the recording. k: the sensor's index. window_s: the Savitzky–Golay window [s]
            when ``cutoff`` is None, else the zero-phase Butterworth's cut-off [Hz].
        geom: the sensors' geometry (the joint carrying sensor k, its axis).
        states: (q, q̇, q̈) (N, n) each [rad, rad/s, rad/s²] to evaluate the model on in
            place of the encoders' five-point-difference states (a study at known states, e.g.
            a simulator's truth: ``benchmarks/bench_calibration.py --true-mount``); only with
            ``cutoff`` given.
    """

    def __init__(
        self,
        robot: SeaRobot,
        log: SeaLog,
        k: int,
        window_s: float,
        geom: SensorGeometry,
        cutoff: float | None,
        states: tuple[FloatArray, FloatArray, FloatArray] | None = None,
    ):
        if states is not None and cutoff is None:
            raise IdentificationError("SensorRecord: states are evaluated only with a cutoff")
        acc_cfg = robot.config.accelerometers[k]
        j = int(geom.joint[k])
        Ts = log.Ts
        q_log, spike_enc = despiked_encoders(robot, log)
        r = Readings.of(
            log, log.acc[:, k, :], saturation_threshold(robot)[k], noise=acc_cfg.noise,
            resolution=acc_cfg.resolution, rate=acc_cfg.rate, cutoff=cutoff, what=acc_cfg.name,
        )  # fmt: skip
        meas = r.filtered
        if cutoff is None:
            settle = window_s
            q, dq, ddq = (np.full_like(q_log, np.nan) for _ in range(3))
            for sl in runs(log.t, Ts, np.all(np.isfinite(q_log), axis=1)):
                if sl.stop - sl.start > savgol_window_length(window_s, Ts):
                    q[sl], dq[sl], ddq[sl] = offline_smooth(q_log[sl], Ts, window_s=window_s)
                else:
                    q[sl], dq[sl], ddq[sl] = q_log[sl], 0.0, 0.0
        else:
            settle = settling_time(cutoff, DEFAULT_ORDER)
            # the model on the unfiltered states, the zero-phase filter after it (below)
            q, dq, ddq = wideband_states(q_log, log.t, Ts) if states is None else states
        prop = OffsetPropagator(robot, geom, "model")
        N, n = log.n_ticks, robot.n
        X = np.stack([q, dq, ddq], axis=2)  # (N, n, 3)
        wP, dwP, aP = np.empty((N, n, 3)), np.empty((N, n, 3)), np.empty((N, n, 3))
        for t in range(N):
            prop.update_from_states(X[t], None)
            wP[t], dwP[t], aP[t] = prop.w_P, prop.dw_P, prop.a_P
        u = geom.axis[k]
        A, L = affine_in_mount(j, u, X, wP, dwP, aP)
        lp = discrete_lowpass(acc_cfg.bandwidth, acc_cfg.filter_order, Ts)
        # an empty cell of an encoder this sensor's model needs (its joint's or an upstream
        # one's: the recursion runs outwards) leaves it without a value there: a gap
        empty = ~(np.all(np.isfinite(A), axis=1) & np.all(np.isfinite(L), axis=(1, 2)))
        keep = r.usable(settle, spike_enc, empty)
        A, L = _lowpass_runs(A, lp), _lowpass_runs(L, lp)
        if cutoff is not None:  # the readings' zero-phase filter, on the model's terms
            A = zero_phase_segments(A, log.t, Ts, cutoff)
            L = zero_phase_segments(L, log.t, Ts, cutoff)
        # whole ticks, as the simulator's channel rounds (np.rint; sensors.lowpass)
        d = latency_ticks(acc_cfg.latency, Ts)
        use = keep.use
        if d > 0:
            A, L, meas = A[:-d], L[:-d], meas[d:]
            use = use[d:] & use[:-d]
        self.t = log.t[d:][use]  # times of the samples used [s]
        self.usable = keep
        self.n_missing, self.n_saturated = keep.n_missing, keep.n_saturated
        self.A, self.L, self.y = A[use], L[use], meas[use]
        self.spec = spec_residual(robot, k, Ts, cutoff, window_s, np.nanmedian(log.q, axis=0))
        g_acc, _ = _variance_gains(Ts, cutoff, window_s)
        #: the filtered residuals are correlated: one independent sample per 1 / g_acc ticks
        self.inflation = 1.0 / g_acc
        self.joint, self.axis = j, u

    def predict(self, p0: FloatArray, R0: FloatArray, b: FloatArray) -> FloatArray:
        """The readings [m/s²] (N, 3) the model predicts at mount (p0 [m] (3,), R0 (3, 3)) in
        the joint's child frame and bias b [m/s²] (3,)."""
        f, _, _ = mount_jacobian(self.A, self.L, p0, R0)
        return f + b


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
    link = robot.model.frames[robot.link_frame_id(acc.link)]
    axis_link = robot.axis_in_link(acc.link)
    return pin.SE3(link.placement) * joint_axis_frame(axis_link)


@dataclass(frozen=True)
class MountParameters:
    """The parameters one accelerometer's fit estimates and their prior (the config's mount
    and bias, ``mount_uncertainty``): ``mode`` "dh" (θ_S, d_S, r_S, α_S, b) or "pose" (p0, a
    rotation vector δφ with R0 = R0_prior exp([δφ]×), b). names; x_prior; scale: the prior's
    standard deviations [rad, m, m/s²]; target: the accuracy targets per parameter; G: the
    DH form's reference frame in the joint's child frame (:func:`_axis_frame`); R_prior."""

    mode: str
    names: tuple[str, ...]
    x_prior: FloatArray
    scale: FloatArray
    target: FloatArray
    G: pin.SE3
    R_prior: FloatArray

    @classmethod
    def of(cls, robot: SeaRobot, k: int, mode: str) -> MountParameters:
        """Sensor k's parameters in ``mode`` ("dh" or "pose") at the robot's mount."""
        acc_cfg = robot.config.accelerometers[k]
        geom = SensorGeometry.from_robot(robot)
        unc = acc_cfg.mount_uncertainty
        P, A_, B = unc.position, unc.angle, unc.bias
        G = _axis_frame(robot, k)
        p_prior, R_prior, b_prior = geom.p0[k], geom.R0[k], geom.bias[k]
        mount = acc_cfg.mount
        if mode == "dh":
            dh0 = (
                np.array([mount.theta_S, mount.d_S, mount.r_S, mount.alpha_S])
                if isinstance(mount, DhMount)
                else _dh_from_mount(G, p_prior, R_prior)
            )
            return cls(
                mode, DH_PARAMS, np.concatenate([dh0, b_prior]),
                np.array([A_, P, P, A_, B, B, B], float),
                np.array([TARGET_ANGLE, TARGET_POSITION, TARGET_POSITION, TARGET_ANGLE]
                         + [TARGET_BIAS] * 3),
                G, R_prior,
            )  # fmt: skip
        return cls(
            mode, POSE_PARAMS, np.concatenate([p_prior, np.zeros(3), b_prior]),
            np.array([P, P, P, A_, A_, A_, B, B, B], float),
            np.array([TARGET_POSITION] * 3 + [TARGET_ANGLE] * 3 + [TARGET_BIAS] * 3),
            G, R_prior,
        )  # fmt: skip

    def mount(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(p0 [m], R0, b [m/s²]) in the joint's child frame at parameters x."""
        if self.mode == "dh":
            p0, R0 = _dh_to_mount(self.G, x[:4])
            return p0, R0, x[4:7]
        return x[:3], self.R_prior @ Rotation.from_rotvec(x[3:6]).as_matrix(), x[6:9]

    def parametrisation_jacobian(self, x: FloatArray) -> FloatArray:
        """∂(p0, φ, b)/∂z (9, p) at parameters x (central differences), z = (x - x_prior) /
        scale, φ the rotation vector of a small rotation of R0 in its own frame."""
        n_p = len(self.names)
        M = np.empty((9, n_p))
        for i in range(n_p):
            dx = np.zeros(n_p)
            dx[i] = 1e-7 * self.scale[i]
            pp, Rp, bp = self.mount(x + dx)
            pm, Rm, bm = self.mount(x - dx)
            M[:3, i] = (pp - pm) / 2e-7
            M[3:6, i] = Rotation.from_matrix(Rm.T @ Rp).as_rotvec() / 2e-7
            M[6:, i] = (bp - bm) / 2e-7
        return M

    def jacobian(
        self, A: FloatArray, L: FloatArray, x: FloatArray, M: FloatArray | None = None
    ) -> FloatArray:
        """∂h/∂z (N, 3, p) [m/s² per prior standard deviation] at parameters x, for the model
        terms A (N, 3), L (N, 3, 3) of
        :func:`~sea_multilink.sensors.accel_model.affine_in_mount`: the model's mount Jacobian
        (:func:`mount_jacobian`) times that of the parametrisation, M
        (:meth:`parametrisation_jacobian` at x, computed when not given)."""
        p0, R0, _ = self.mount(x)
        _, dh_dp, dh_dphi = mount_jacobian(A, L, p0, R0)
        if M is None:
            M = self.parametrisation_jacobian(x)
        J = np.einsum("nij,jk->nik", dh_dp, M[:3]) + np.einsum("nij,jk->nik", dh_dphi, M[3:6])
        J += M[6:][None]
        return J  # type: ignore[no-any-return]


def _robust_loss(n_data: int, c: float):
    """soft_l1 with threshold √c on the first ``n_data`` residuals, plain squares on the
    rest (the prior): least_squares' callable loss, z = f², returns (ρ, ρ', ρ'')."""

    def loss(z: FloatArray) -> FloatArray:
        out = np.empty((3, len(z)))
        zd = z[:n_data]
        t = 1.0 + zd / c
        out[0, :n_data] = 2.0 * c * (np.sqrt(t) - 1.0)
        out[1, :n_data] = 1.0 / np.sqrt(t)
        out[2, :n_data] = -0.5 / c * t**-1.5
        out[0, n_data:], out[1, n_data:], out[2, n_data:] = z[n_data:], 1.0, 0.0
        return out

    return loss


def information_factor(H: FloatArray, i: int, target_z: float) -> float:
    """How many times the data information H (p, p) (in prior standard deviations; the
    posterior covariance is (H + I)⁻¹) must grow for parameter i's posterior standard error
    to reach ``target_z`` (prior standard deviations): c with ((c H + I)⁻¹)_ii = target_z².

    For the same motion recorded c times as long, H grows c times (independent samples; the
    prior stays), so the standard error falls as 1/√c once the data dominate the prior.
    Returns 1.0 when it already meets the target, inf when no c < 1e12 reaches it (a
    direction the motion cannot see).
    """
    n = len(H)

    def excess(log_c: float) -> float:
        cov = np.linalg.inv(math.exp(log_c) * H + np.eye(n))
        return math.log(math.sqrt(max(cov[i, i], 1e-300))) - math.log(target_z)

    if excess(0.0) <= 0.0:
        return 1.0
    if excess(math.log(1e12)) > 0.0:
        return float("inf")
    return math.exp(brentq(excess, 0.0, math.log(1e12), xtol=1e-6))


def calibrate_accelerometer(
    robot: SeaRobot,
    log: SeaLog,
    sensor: str,
    *,
    mode: CalibrationMode = "auto",
    window_s: float = DEFAULT_WINDOW_S,
    cutoff: float | None = DEFAULT_CUTOFF_HZ,
    rank_tol: float = 1e-6,
    warn_se: float = 0.5,
    robust_sd: float = 3.0,
) -> MountEstimate:
    """Estimate one accelerometer's mount and bias from a log (see the module docstring).

    Args:
        robot: kinematics, the sensor's specs (noise, range, bandwidth, latency, rate), the
            prior mount and bias (the config's values: the starting point and the prior's
            mean) and the prior's ``mount_uncertainty``.
        log: a run with the sensor's joint moving (and the others still, or moving:
            the model handles both).
        sensor: accelerometer name. mode: "dh" (seven parameters), "pose" (nine), or
            "auto": the form the config's mount is written in.
        cutoff: zero-phase Butterworth cutoff [Hz] applied to the encoders *and* to the
            accelerometer readings (:mod:`.states`; the same filter on both sides of the
            residual), or None for the Savitzky–Golay ``offline_smooth`` of the encoders
            only, with window ``window_s`` [s] (docs/identification.md compares them).
        rank_tol: relative singular value (of the prior-scaled data Jacobian) below which a
            direction is unobservable (numerically zero).
        warn_se: a posterior standard error above this fraction of the prior's, or above
            the accuracy targets (TARGET_POSITION, TARGET_ANGLE, TARGET_BIAS), is warned
            about (the data barely determine that parameter).
        robust_sd: threshold of the soft_l1 loss, in standard deviations of the residual
            the spec explains.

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
    acc_cfg = robot.config.accelerometers[k]
    if mode == "auto":
        mode = "dh" if isinstance(acc_cfg.mount, DhMount) else "pose"
    geom = SensorGeometry.from_robot(robot)
    model = SensorRecord(robot, log, k, window_s, geom, cutoff)
    par = MountParameters.of(robot, k, mode)
    names, scale, x_prior, mount_of = par.names, par.scale, par.x_prior, par.mount
    counts = model.usable.counts()
    if len(model.y) < 10 * len(names):
        left = ", ".join(f"{v} {n}" for n, v in counts.items() if v)
        raise IdentificationError(
            f"calibration of '{sensor}': {len(model.y)} usable samples of {log.n_ticks} "
            f"(left out: {left}); at least {10 * len(names)} needed"
        )

    # data residuals in units of the spec's standard deviation, divided by √inflation so
    # that their sum of squares counts independent samples only (the filtered residuals
    # are correlated); the prior's residuals are z = (x - x_prior) / prior std
    unit = model.spec * math.sqrt(model.inflation)
    n_data = 3 * len(model.y)

    def resid_data(z: FloatArray) -> FloatArray:
        p0, R0, b = mount_of(x_prior + z * scale)
        return ((model.predict(p0, R0, b) - model.y) / unit).ravel()

    def resid(z: FloatArray) -> FloatArray:
        return np.concatenate([resid_data(z), z])

    def jac_data(z: FloatArray) -> FloatArray:
        J = par.jacobian(model.A, model.L, x_prior + z * scale)
        return J.reshape(n_data, len(names)) / unit

    def jac(z: FloatArray) -> FloatArray:
        return np.vstack([jac_data(z), np.eye(len(names))])

    f0 = robust_sd / math.sqrt(model.inflation)  # robust_sd spec std in residual units
    sol = least_squares(
        resid,
        np.zeros(len(names)),
        jac=jac,
        method="trf",
        loss=_robust_loss(n_data, f0**2),
        x_scale=1.0,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
    )
    z = sol.x
    x = x_prior + z * scale
    p0, R0, b = mount_of(x)
    r = model.predict(p0, R0, b) - model.y
    J = jac_data(z)  # columns in prior standard deviations
    _, sv, Vt = np.linalg.svd(J, full_matrices=False)
    null = sv < rank_tol * sv[0]
    # residual variance beyond the spec's inflates the covariance (never deflates it)
    s2 = max(1.0, float(np.mean((r / model.spec) ** 2)))
    cov_z = np.linalg.inv(J.T @ J / s2 + np.eye(len(names)))
    se_z = np.sqrt(np.maximum(np.diag(cov_z), 0.0))
    se = se_z * scale
    weight_null = np.sum(Vt[null] ** 2, axis=0) if null.any() else np.zeros(len(names))
    # A parameter is reported only when the unobservable directions leave it untouched (under
    # 1 % of its squared weight): otherwise its value is the prior's.
    observable = weight_null <= 0.01
    se[~observable] = np.nan
    unobs = []
    for v in Vt[null]:
        order = np.argsort(-np.abs(v))
        unobs.append(" ".join(f"{v[i]:+.2f}·{names[i]}" for i in order if abs(v[i]) >= 0.1))
    target = par.target
    # guidance: the recording of the same motion that would bring each weakly determined
    # parameter within its target (the data's information grows ∝ the usable time, the prior
    # and the samples left out at the edges stay)
    t_used = len(model.y) * log.Ts
    t_edges = counts.get("edge", 0) * log.Ts
    needed = {
        names[i]: t_used * information_factor(J.T @ J / s2, i, target[i] / scale[i]) + t_edges
        for i in range(len(names))
        if observable[i] and se[i] > target[i]
    }

    def guidance(i: int) -> str:
        if names[i] not in needed:
            return ""
        if not math.isfinite(needed[names[i]]):
            return "; no length of this motion would bring it within its target: change the motion"
        return (
            f"; about {needed[names[i]]:.3g} s of the same motion (this one: {t_used:.3g} s "
            f"used) would bring it within its target {target[i]:.3g}"
        )

    warnings = tuple(
        f"{names[i]} is weakly determined by this motion: standard error {se[i]:.3g} "
        f"({100 * se_z[i]:.0f} % of the prior's {scale[i]:.3g}, mount_uncertainty)" + guidance(i)
        for i in range(len(names))
        if observable[i] and (se_z[i] > warn_se or se[i] > target[i])
    )
    rms = np.sqrt(np.mean(r**2, axis=0))
    n_outliers = int(np.count_nonzero(np.max(np.abs(r), axis=1) > 5.0 * model.spec))
    return MountEstimate(
        sensor=sensor,
        joint=robot.joint_names[model.joint],
        mode=mode,
        names=names,
        value=x,
        std_error=se,
        observable=observable,
        unobservable=tuple(unobs),
        hint=_hint(unobs),
        p0=p0,
        R0=R0,
        bias=np.asarray(b, float),
        rms_residual=rms,
        n_used=len(model.y),
        n_saturated=model.n_saturated,
        n_missing=model.n_missing,
        extra={
            "left_out": counts,
            "n_near_saturation": model.usable.n_near_saturation,
            "n_outliers": n_outliers,
            "settle_s": model.usable.settle_s,
            "needed_duration_s": needed,
        },
        singular_values=sv,
        cond=float(sv[0] / sv[~null][-1]) if (~null).any() else float("inf"),
        spec_rms=model.spec,
        spec_ratio=rms / model.spec,
        warnings=warnings,
        residuals=-r,
        residual_t=model.t,
    )


@dataclass(frozen=True)
class GyroEstimate:
    """Result of one gyroscope's bias calibration (:func:`calibrate_gyro`).

    Attributes:
        sensor, joint: names (the IMU's accelerometer and the joint carrying its link).
        bias: gyro bias in the sensor frame [rad/s], (3,); std_error: its standard error
            [rad/s] (3,), from the residuals, counting one independent sample per filter
            length.
        R0: the mount rotation used (the accelerometer's calibrated one when given).
        rotation_offset: the small rotation δφ [rad] (3,) of the gyro's own frame against
            R0 that the gyro's readings prefer (R_gyro = R0 exp([δφ]×), least squares
            together with the bias); NaN in directions this motion cannot see (a rotation
            about the only axis the link turned about). Its norm is the disagreement between
            the gyro and its accelerometer's mount: it should be within its standard error
            (rotation_offset_se) for a gyro on the same die.
        rms_residual: per axis [rad/s], readings - model at the fitted bias. spec_rms: the
            RMS the spec explains (noise and resolution through the readings' filter, the
            link encoders' quantisation differentiated once); spec_ratio: their ratio.
        n_used: samples used; left_out: counts by reason (:mod:`.edges`).
    """

    sensor: str
    joint: str
    bias: FloatArray
    std_error: FloatArray
    R0: FloatArray
    rotation_offset: FloatArray
    rotation_offset_se: FloatArray
    rms_residual: FloatArray
    spec_rms: float
    spec_ratio: FloatArray
    n_used: int
    left_out: dict[str, int] = field(default_factory=dict)


def calibrate_gyro(
    robot: SeaRobot,
    log: SeaLog,
    sensor: str,
    *,
    R0: FloatArray | None = None,
    cutoff: float = DEFAULT_CUTOFF_HZ,
    rank_tol: float = 1e-3,
) -> GyroEstimate:
    """Estimate a gyroscope's bias with its accelerometer's mount rotation, and check that
    rotation against the gyro's own readings.

    The model (:mod:`sea_multilink.sensors.gyro_model`) is h = R0ᵀ ω_B(q, q̇) + b, ω_B the
    link's angular velocity in its joint's child frame from the encoders' zero-phase states
    (the same filter as the accelerometer's calibration, applied to the gyro readings too),
    through the gyro's own low-pass and latency. Linear in b: b is the mean residual over the
    usable samples (edges of the log, of gaps, dropouts and saturated samples left out,
    :mod:`.edges`: a log that starts or stops in motion rings there). The rotation check
    fits (δφ, b) to h ≈ R0ᵀ ω + [R0ᵀ ω]× δφ + b (first order in δφ) by least squares,
    directions with singular value below ``rank_tol`` of the largest left out (NaN).

    Args:
        robot: kinematics and the gyro's spec (the config's ``gyro`` block of ``sensor``).
        log: a run with gyro columns in which the sensor's link turns.
        sensor: the IMU's name (its accelerometer's). R0: mount rotation in the joint's
            child frame (default: the robot's, e.g. ``MountEstimate.R0`` of that sensor's
            accelerometer calibration). cutoff: the zero-phase filter's cutoff [Hz].

    Raises:
        IdentificationError: unknown sensor, no gyro in its config or in the log, too few
            usable samples.
    """
    if sensor not in robot.sensor_names:
        raise IdentificationError(
            f"no IMU '{sensor}' on robot '{robot.config.name}'; its sensors are "
            f"{list(robot.sensor_names)}"
        )
    k = robot.sensor_names.index(sensor)
    g_cfg = robot.config.accelerometers[k].gyro
    if g_cfg is None:
        raise IdentificationError(
            f"sensor '{sensor}' has no gyro in the config ({robot.config.path}, "
            f"accelerometers[{k}].gyro); add a gyro: block (docs/config.md, 'Gyroscopes')"
        )
    if log.gyro is None or not np.isfinite(log.gyro[:, k]).any():
        raise IdentificationError(
            f"the log has no gyro.{sensor}.x/y/z samples (gyros in it: {list(log.gyro_sensors)})"
        )
    Ts = log.Ts
    geom = SensorGeometry.on_bodies(robot)
    j = int(geom.joint[k])
    R = geom.R0[k] if R0 is None else np.asarray(R0, float).reshape(3, 3)
    assert g_cfg.rate is not None and g_cfg.bandwidth is not None  # filled by the config
    assert g_cfg.filter_order is not None and g_cfg.latency is not None
    q_log, spike_enc = despiked_encoders(robot, log)
    rd = Readings.of(
        log, log.gyro[:, k, :], g_cfg.range * (1.0 - SATURATION_MARGIN) - 0.5 * g_cfg.resolution,
        noise=g_cfg.noise, resolution=g_cfg.resolution, rate=g_cfg.rate, cutoff=cutoff,
        what=f"{sensor}'s gyro",
    )  # fmt: skip
    q, dq, _ = wideband_states(q_log, log.t, Ts)  # the filter goes after the model (below)
    y = rd.filtered
    one = GyroGeometry(
        sensor=np.array([k], np.int64), joint=np.array([j], np.int64),
        R0=np.eye(3)[None].copy(), bias=np.zeros((1, 3)),
    )  # fmt: skip
    model = TreeGyroModel(robot, one)
    X = np.stack([q, dq], axis=2)
    w_body = np.array([model.evaluate(x, jacobian=False)[0][0].copy() for x in X])  # (N, 3)
    empty = ~np.all(np.isfinite(w_body), axis=1)  # an empty cell of an encoder it needs
    keep = rd.usable(settling_time(cutoff, DEFAULT_ORDER), spike_enc, empty)
    w_body = _lowpass_runs(w_body, discrete_lowpass(g_cfg.bandwidth, g_cfg.filter_order, Ts))
    w_body = zero_phase_segments(w_body, log.t, Ts, cutoff)
    d = latency_ticks(g_cfg.latency, Ts)
    use = keep.use
    if d > 0:
        w_body, y = w_body[:-d], y[d:]
        use = use[d:] & use[:-d]
    w_s, y = w_body[use] @ R, y[use]  # rows: R0ᵀ ω
    N = len(y)
    if N < 60:
        raise IdentificationError(
            f"gyro calibration of '{sensor}': {N} usable samples of {log.n_ticks}; at least "
            "60 needed"
        )
    r0 = y - w_s
    b = r0.mean(axis=0)
    r = r0 - b
    g_read, g_d = _variance_gains_first(Ts, cutoff)
    n_eff = N * g_read  # one independent sample per 1 / g_read ticks
    se = r.std(axis=0) / math.sqrt(n_eff)
    # rotation check: y - R0ᵀω ≈ [R0ᵀω]× δφ + b  (the cross-product matrix of -δφ × f)
    S = np.zeros((N, 3, 6))
    S[:, 0, 1], S[:, 0, 2] = -w_s[:, 2], w_s[:, 1]
    S[:, 1, 0], S[:, 1, 2] = w_s[:, 2], -w_s[:, 0]
    S[:, 2, 0], S[:, 2, 1] = -w_s[:, 1], w_s[:, 0]
    S[:, :, 3:] = np.eye(3)
    J = S.reshape(3 * N, 6)
    U, sv, Vt = np.linalg.svd(J, full_matrices=False)
    keep_dir = sv > rank_tol * sv[0]
    coef = Vt[keep_dir].T @ ((U[:, keep_dir].T @ r0.ravel()) / sv[keep_dir])
    cov = Vt[keep_dir].T @ np.diag(1.0 / sv[keep_dir] ** 2) @ Vt[keep_dir]
    s2 = float(np.mean(r**2)) / g_read
    phi, phi_se = coef[:3].copy(), np.sqrt(np.maximum(np.diag(cov)[:3] * s2, 0.0))
    blind = np.sum(Vt[~keep_dir][:, :3] ** 2, axis=0) > 0.01 if (~keep_dir).any() else []
    phi[blind], phi_se[blind] = np.nan, np.nan
    # every joint's rate error reaches each axis at most in full (an upper bound)
    spec = math.sqrt(
        g_read * (g_cfg.noise**2 + g_cfg.resolution**2 / 12.0)
        + g_d * float(np.sum(robot.link_encoder_step**2)) / 12.0
    )
    rms = np.sqrt(np.mean(r**2, axis=0))
    return GyroEstimate(
        sensor=sensor,
        joint=robot.joint_names[j],
        bias=b,
        std_error=se,
        R0=R,
        rotation_offset=phi,
        rotation_offset_se=phi_se,
        rms_residual=rms,
        spec_rms=spec,
        spec_ratio=rms / spec,
        n_used=N,
        left_out=keep.counts(),
    )


def _variance_gains_first(Ts: float, cutoff: float) -> tuple[float, float]:
    """Variance gains for white noise of the zero-phase filter, and of the filter followed by
    one central difference [1, 1/s²]: sums of squared impulse responses."""
    n = 4001
    delta = np.zeros(n)
    delta[n // 2] = 1.0
    x = zero_phase(delta, Ts, cutoff)
    return float(np.sum(x**2)), float(np.sum(np.gradient(x, Ts) ** 2))
