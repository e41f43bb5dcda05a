"""From logs to result files: the steps the ``identify`` and ``calibrate`` commands run.

identify: K per joint from a static stiffness log where its holds load the joint
(:mod:`.stiffness`), else from the excitation log's motor side with K as an unknown
(:mod:`.motor_dynamics`), else the config's K, with the reason; filtered states
(:mod:`.states`); link side (Eq. 6 for one joint, the base-parameter regressor with physical
consistency for an arm, poorly determined combinations left at the URDF's values,
:mod:`.link_dynamics`); motor side per joint; validation on another log (Figure 14):
predicted against measured torque, RMS and max error per joint, link side (τ_sp) and motor
side (τ_m). Everything left out is listed with its reason in ``DynamicsResult.left_out``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.errors import IdentificationError
from sea_multilink.identification import link_dynamics as ld
from sea_multilink.identification.accel_calibration import (
    GyroEstimate,
    MountEstimate,
    calibrate_accelerometer,
    calibrate_gyro,
)
from sea_multilink.identification.excitation import FRICTION_RESIDUAL
from sea_multilink.identification.lsq import DEFAULT_MAX_COND, DEFAULT_MAX_REL_SE
from sea_multilink.identification.motor_dynamics import (
    DEFAULT_MIN_SPEED,
    MotorFit,
    fit_motor,
    predict_motor_torque,
    sliding_samples,
    stick_margin,
)
from sea_multilink.identification.results import (
    DynamicsResult,
    JointDynamics,
    ParameterValue,
    SensorCalibrationResult,
    utc_now,
)
from sea_multilink.identification.states import (
    DEFAULT_CUTOFF_HZ,
    IdStates,
    id_states,
    noise_gain,
)
from sea_multilink.identification.stiffness import (
    StiffnessFit,
    fit_stiffness,
    static_samples,
    unloaded_reason,
)
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


def _errors(pred: FloatArray, meas: FloatArray) -> dict[str, float]:
    known = np.isfinite(pred) & np.isfinite(meas)  # NaN: left out near an empty cell
    if not known.any():  # e.g. a motor encoder without a sample in the whole log
        return dict.fromkeys(("rms_error", "max_error", "rms_torque", "relative_rms"), math.nan)
    pred, meas = pred[known], meas[known]
    e = pred - meas
    rms_meas = float(np.sqrt(np.mean(meas**2)))
    rms = float(np.sqrt(np.mean(e**2)))
    return {
        "rms_error": rms,
        "max_error": float(np.max(np.abs(e))),
        "rms_torque": rms_meas,
        "relative_rms": rms / rms_meas if rms_meas > 0 else float("inf"),
    }


def _rig_to_pi(robot: SeaRobot, beta: FloatArray) -> FloatArray:
    """Physically consistent π of the single link whose Eq. 6 parameters are ``beta``
    (J_link, mgl_x, mgl_y, C_link): fit the Pinocchio regressor to the Eq. 6 model's torques
    at random states, with the URDF as the prior for what Eq. 6 does not fix."""
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (200, 1))
    dq = rng.uniform(-3, 3, (200, 1))
    ddq = rng.uniform(-10, 10, (200, 1))
    tau = ld.rig_regressor(q[:, 0], dq[:, 0], ddq[:, 0]) @ beta
    fit = ld.fit_multilink(robot, q, dq, ddq, tau[:, None], max_cond=1e12, max_rel_se=1e9)
    return fit.value


def identify_dynamics(
    robot: SeaRobot,
    log: SeaLog,
    *,
    validate: SeaLog | None = None,
    stiffness_log: SeaLog | None = None,
    dynamic_stiffness: bool = True,
    max_k_rel_se: float = 0.0025,
    cutoff: float = DEFAULT_CUTOFF_HZ,
    min_speed: float = DEFAULT_MIN_SPEED,
    max_cond: float = DEFAULT_MAX_COND,
    max_rel_se: float = DEFAULT_MAX_REL_SE,
    subsample: int = 4,
    link_states: str = "wideband",
    sources: dict[str, str] | None = None,
) -> DynamicsResult:
    """Identify K, the link side and the motor side from contact-free logs; validate on
    ``validate`` when given.

    Args:
        stiffness_log: static holds: K of every joint they load (:mod:`.stiffness`).
        dynamic_stiffness: K of the other joints from ``log``'s motor side (Eq. 7 with K),
            returned when its standard error is at most ``max_k_rel_se`` of its value
            (0.25 %: a 1 % error is then four standard errors away); else the motion does
            not load the joint enough and the config's K is kept, with the reason.
        cutoff: the zero-phase filter's cutoff [Hz] (:mod:`.states`).
        min_speed: motor speed below which samples are left out of the motor fit [rad/s].
        max_cond, max_rel_se: the excitation check (:mod:`.lsq`).
        subsample: the arm's link-side fit uses every ``subsample``-th filtered tick (the
            filter leaves neighbouring ticks correlated anyway; 4 at 2 ms and 10 Hz keeps
            about 6 samples per independent one).
        link_states: "wideband": the link regressor is evaluated on the unfiltered
            five-point-difference states and its columns filtered like the torque (exact for
            a model linear in its parameters, :func:`.states.id_states`); "filtered": on the
            filtered states (version 0.1; docs/identification.md compares the two).
        sources: recorded in the result file (log paths).

    Raises:
        IdentificationError: too little excitation for the single-joint link side or for
            the motor side of every joint (naming the rule that failed and its figures); for
            a single joint, a stiffness log that cannot determine K. A motor side that fails
            on some joints only is left out for them (their config values are kept and
            ``left_out`` says why); the other joints' results stand.
    """
    n = robot.n
    K = robot.K.copy()
    stiff: list[StiffnessFit | None] = [None] * n
    why_not: dict[int, list[str]] = {j: [] for j in range(n)}
    if stiffness_log is not None:
        for j in range(n):
            sm = static_samples(stiffness_log, j)
            try:
                stiff[j] = fit_stiffness(
                    sm.deflection, sm.torque, sm.direction, joint=robot.joint_names[j]
                )
                K[j] = stiff[j].K  # type: ignore[union-attr]
            except IdentificationError as e:
                if n == 1 and not dynamic_stiffness:
                    raise
                why_not[j].append(f"static holds: {unloaded_reason(robot, sm, j)} ({e})")
    steps = (robot.link_encoder_step, robot.motor_encoder_step)
    if link_states not in ("wideband", "filtered"):
        raise ValueError(f"link_states must be 'wideband' or 'filtered', not {link_states!r}")
    regressor = ld.regressor_function(robot) if link_states == "wideband" else None
    S = id_states(log, cutoff=cutoff, encoder_steps=steps, link_regressor=regressor)
    Ts = log.Ts
    motors: list[MotorFit | None] = []
    motor_failed: dict[int, str] = {}
    k_dyn: dict[int, ParameterValue] = {}
    for j, name in enumerate(robot.joint_names):
        kw: dict[str, Any] = dict(joint=name, Ts=Ts, min_speed=min_speed, max_cond=max_cond,
                                  max_rel_se=max_rel_se)  # fmt: skip
        if stiff[j] is None and dynamic_stiffness:
            try:
                mk = fit_motor(S, K, j, stiffness=True, **kw)
            except IdentificationError as e:
                why_not[j].append(f"dynamic data: {e}")
            else:
                k, se = float(mk.fit.value[3]), float(mk.fit.std_error[3])
                if se <= max_k_rel_se * abs(k):
                    K[j] = k
                    k_dyn[j] = ParameterValue(k, se)
                    motors.append(mk)
                    continue
                rms = float(np.sqrt(np.mean(S.tau_sp(robot.K)[:, j] ** 2)))
                why_not[j].append(
                    f"dynamic data: the motion loads it with {rms:.3g} N·m RMS, too little: "
                    f"K = {k:.4g} ± {se:.2g} N·m/rad ({100 * se / abs(k):.2g} % > "
                    f"{100 * max_k_rel_se:g} %)"
                )
        try:
            motors.append(fit_motor(S, K, j, **kw))
        except IdentificationError as e:
            motors.append(None)
            motor_failed[j] = str(e)
    if len(motor_failed) == n:  # nothing identified on any joint: the data are the problem
        raise IdentificationError("; ".join(motor_failed.values()))
    sl = slice(0, None, max(int(subsample), 1))
    per_independent = 1.0 / (2.0 * cutoff * Ts)  # filtered samples are correlated
    joints: list[JointDynamics] = []
    base: dict[str, Any] = {}
    x_link: FloatArray | None = None
    rig_fit = None
    multi = None
    left_out: list[str] = []
    for j, name in enumerate(robot.joint_names):
        if j in motor_failed:
            left_out.append(
                f"{name}.J_m, {name}.f_v, {name}.f_c: not identified, the config's "
                f"J_m = {robot.J_m[j]:g} kg·m², f_v = {robot.f_v[j]:g} N·m·s/rad, "
                f"f_c = {robot.f_c[j]:g} N·m are used: {motor_failed[j]}"
            )
        if stiff[j] is None and j not in k_dyn:
            reasons = why_not[j] or ["no stiffness log, and dynamic_stiffness=False"]
            left_out.append(
                f"{name}.K: not identified, the config's {robot.K[j]:g} N·m/rad is used: "
                + "; ".join(reasons)
            )
    if n == 1:
        psi = (
            S.Y_link[:, 0] if S.Y_link is not None
            else ld.rig_regressor(S.q[:, 0], S.dq[:, 0], S.ddq[:, 0])
        )  # fmt: skip
        rig_fit = ld.fit_rig_regressor(
            psi, S.tau_sp(K)[:, 0], max_cond=max_cond, max_rel_se=max_rel_se,
            samples_per_independent=per_independent,
        )  # fmt: skip
        x_link = _rig_to_pi(robot, rig_fit.value)
        base = {
            "names": list(rig_fit.names),
            "value": rig_fit.value,
            "std_error": rig_fit.std_error,
            "cond": rig_fit.cond,
        }
    else:
        W = (
            S.Y_link[sl].reshape(-1, 11 * n) if S.Y_link is not None
            else ld.stacked_regressor(robot, S.q[sl], S.dq[sl], S.ddq[sl])
        )  # fmt: skip
        multi = ld.fit_multilink_regressor(
            robot, W, S.tau_sp(K)[sl], max_cond=max_cond, max_rel_se=max_rel_se,
            samples_per_independent=per_independent / max(int(subsample), 1),
        )  # fmt: skip
        x_link = multi.value
        left_out += [f"link side: {t}" for t in multi.left_at_prior]
        base = {
            "rank": multi.base.rank,
            "names": list(multi.base.names),
            "value": multi.base_value,
            "std_error": multi.base_std_error,
            "cond": multi.cond,
            "consistent": multi.consistent,
            "left_at_prior": list(multi.left_at_prior),
        }
    for j, name in enumerate(robot.joint_names):
        params: dict[str, ParameterValue] = {}
        diag: dict[str, Any] = {}
        sf = stiff[j]
        if sf is not None:
            params["K"] = ParameterValue(sf.K, sf.std_error)
            diag["stiffness"] = {
                "source": "static holds",
                "n_samples": sf.n_samples,
                "rms_residual": sf.rms_residual,
                "hysteresis": sf.hysteresis,
            }
        elif j in k_dyn:
            params["K"] = k_dyn[j]
            diag["stiffness"] = {"source": "dynamic (motor side, Eq. 7 with K)"}
            if why_not[j]:
                diag["stiffness"]["static"] = why_not[j][0]
        else:
            diag["stiffness"] = "not identified (" + "; ".join(why_not[j] or ["-"]) + ")"
        if rig_fit is not None:
            for i, p in enumerate(rig_fit.names):
                params[p] = ParameterValue(float(rig_fit.value[i]), float(rig_fit.std_error[i]))
            diag["link"] = {"cond": rig_fit.cond, "rms_residual": rig_fit.rms_residual}
        elif multi is not None:
            c = multi.value[10 * n + j]
            ci = list(multi.base.independent).index(10 * n + j)
            held = multi.held_share is not None and multi.held_share[ci] > ld.HELD_SHARE_LIMIT
            # along a direction left at the prior the value is the URDF's, not the data's:
            # no standard error, and the config's C_link stands (apply_calibration)
            params["C_link"] = ParameterValue(
                float(c), math.nan if held else float(multi.base_std_error[ci]), not held
            )
            diag["link"] = {"cond": multi.cond, "rms_residual": float(multi.rms_residual[j])}
        mj = motors[j]
        if mj is None:
            diag["motor"] = f"not identified, the config's values are used ({motor_failed[j]})"
        else:
            mf = mj.fit
            for i, p in enumerate(mf.names[:3]):
                params[p] = ParameterValue(float(mf.value[i]), float(mf.std_error[i]))
            diag["motor"] = {
                "cond": mf.cond,
                "rms_residual": mf.rms_residual,
                "n_samples": mf.n_samples,
                "n_excluded_slow": mj.n_excluded_slow,
                "n_near_slow": mj.n_near_slow,
                "stick_margin_s": mj.stick_margin_s,
                "min_speed": min_speed,
                "active_bounds": list(mf.active_bounds),
            }
        joints.append(JointDynamics(name, params, diag))
    config_motor = np.column_stack([robot.J_m, robot.f_v, robot.f_c])
    motor_beta = [
        m.fit.value[:3] if m is not None else config_motor[j] for j, m in enumerate(motors)
    ]
    K_se = np.array(
        [
            s.std_error if (s := stiff[j]) is not None
            else k_dyn[j].std_error if j in k_dyn
            else 0.0  # the config's K: its error is not the noise's
            for j in range(n)
        ]
    )  # fmt: skip
    # the fit against its own training data: a log the model cannot follow (contact, a
    # load, a wrong frame) leaves residuals far above the noise however well the fit
    # converged, and then the parameters are not the robot's
    training_fit = validate_dynamics(
        robot, S, K, x_link, rig_fit, motor_beta, min_speed=min_speed, K_std_error=K_se
    )
    validation: dict[str, Any] = {}
    series: dict[str, Any] = {}
    if validate is not None:
        V = id_states(validate, cutoff=cutoff, encoder_steps=steps, link_regressor=regressor)
        truth = None
        if validate.truth is not None:  # simulated: also against the true spring torque
            T = validate.truth  # with the log's empty cells, so that the rows are V's
            truth = id_states(
                replace(validate, q=np.where(np.isnan(validate.q), np.nan, T.q),
                        theta=np.where(np.isnan(validate.theta), np.nan, T.theta)),
                cutoff=cutoff,
            )  # fmt: skip
        validation = validate_dynamics(
            robot, V, K, x_link, rig_fit, motor_beta, truth, series, min_speed=min_speed,
            K_std_error=K_se,
        )  # fmt: skip
    return DynamicsResult(
        robot=robot.config.name,
        joints=joints,
        link_parameters=[float(v) for v in x_link] if x_link is not None else None,
        base=base,
        sources={"cutoff_hz": str(cutoff), **(sources or {})},
        date=utc_now(),
        validation=validation,
        validation_series=series,
        training_fit=training_fit,
        left_out=left_out,
        samples={
            "training_edge": S.n_edge,
            "training_missing": S.n_missing,
            "training_spike": S.n_spike,
            "training_empty": S.n_empty,
            "training_near_empty": S.n_near_empty,
            "training_left_out_joint": dict(
                zip(robot.joint_names, S.n_left_out_joint, strict=True)
            ),
            "edge_s": S.edge_s,
        },
    )


def measured_torque_noise(robot: SeaRobot, K: FloatArray, cutoff: float, Ts: float) -> FloatArray:
    """RMS [N·m] per joint of what the encoders' quantisation leaves in the filtered measured
    spring torque K (θ - q): K sqrt(Δ_link² + Δ_motor²) / sqrt(12) times the filter's
    :func:`noise_gain` (quantisation as white noise, which it is for a moving joint).

    A joint whose torque is small sees this floor as a large share of its torque RMS: no
    model can validate better against the measured torque than floor / τ_rms. The
    validation reports it per joint ("noise_floor"), beside the plain ratio
    (docs/identification.md: the ur5_sea wrist roll, 1.03 % of its torque RMS against the
    measured torque, at this floor, 0.37 % against the true torque; 2026-12-17)."""
    step = np.hypot(robot.link_encoder_step, robot.motor_encoder_step)
    return np.asarray(K, float) * step / np.sqrt(12.0) * noise_gain(Ts, cutoff)


#: A validation whose RMS error on a side exceeds this multiple of what the noise explains
#: (:func:`expected_validation_rms`) fails: ``identify`` says so and exits 1. The RMS of a
#: 10 s validation run at a 10 Hz cutoff averages about 200 independent samples, so its own
#: scatter is about 5 %; on correct models the ratio is 0.4-2.2 (the xArm7 and the rig:
#: docs/identification.md).
VALIDATION_LIMIT = 3.0


def expected_validation_rms(
    robot: SeaRobot,
    K: FloatArray,
    cutoff: float,
    Ts: float,
    K_std_error: FloatArray | None = None,
    deflection_rms: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The validation RMS error [N·m] per joint that noise alone explains, (link, motor):

    - link side: the measured τ_sp's encoder quantisation, :func:`measured_torque_noise`,
      and the identified K's own standard error [N·m/rad] times the validation run's
      RMS deflection θ − q [rad] (K is determined by noisy data too: the xArm7's joint 2,
      K from the holds 1.4 % = 1.8 standard errors off, validated its motor side at 3.6 x
      the rest of the noise);
    - motor side: those, the logged τ_m's current noise (``motor_torque_noise``) through
      the filter (:func:`noise_gain`), and :data:`~.excitation.FRICTION_RESIDUAL` f_c (the
      filtered Coulomb step at the reversals, 1-5 % of f_c in the iiwa's motor fits);
    each added in quadrature."""
    k_term = (
        np.zeros(robot.n)
        if K_std_error is None or deflection_rms is None
        else np.asarray(K_std_error, float) * np.asarray(deflection_rms, float)
    )
    link = np.hypot(measured_torque_noise(robot, K, cutoff, Ts), k_term)
    motor = np.sqrt(
        link**2
        + (robot.motor_torque_noise * noise_gain(Ts, cutoff)) ** 2
        + (FRICTION_RESIDUAL * robot.f_c) ** 2
    )
    return link, motor


def validation_failures(validation: dict[str, Any], run: str = "validation") -> list[str]:
    """One line per joint and side whose validation error is over :data:`VALIDATION_LIMIT` x
    what the noise explains (``validate_dynamics``'s "ratio"), naming the likely causes.
    ``run`` names the data in the lines: "validation", or "training fit" for
    ``DynamicsResult.training_fit`` (the fit against its own log: a contact there left the
    SO-101's link side at 1200-8700 x, a contact-free log at 0.6-1.3 x)."""
    out = []
    for name, v in validation.items():
        for side in ("link", "motor"):
            e = v[side]
            if e.get("passed", True):
                continue
            causes = (
                "a link model the data do not follow: a wrong URDF inertia or frame, contact, "
                "an unmodelled load, a K far from the true one"
                if side == "link"
                else "a motor model the validation run does not follow: friction that differs "
                "between the runs (temperature, wear) or is not Coulomb + viscous (Stribeck), "
                "a wrong gear or torque constant, a K far from the true one"
            )
            out.append(
                f"{run} of '{name}' {side} side: RMS error {e['rms_error']:.4g} N·m is "
                f"{e['ratio']:.1f} x the {e['expected_rms']:.2g} N·m the noise explains "
                f"(limit {VALIDATION_LIMIT:g} x; {100 * e['relative_rms']:.2f} % of the torque "
                f"RMS): likely {causes}"
            )
    return out


def validate_dynamics(
    robot: SeaRobot,
    V: IdStates,
    K: FloatArray,
    x_link: FloatArray | None,
    rig_fit: ld.LinearFit | None,
    motor_beta: list[FloatArray],
    truth: IdStates | None = None,
    series: dict[str, Any] | None = None,
    *,
    min_speed: float = DEFAULT_MIN_SPEED,
    K_std_error: FloatArray | None = None,
) -> dict[str, Any]:
    """Per joint: link side (predicted vs measured τ_sp) and motor side (τ_m, from
    ``motor_beta[j]`` = (J_m, f_v, f_c): the fit's, or the config's where it was left out)
    errors, each with the RMS the noise explains (:func:`expected_validation_rms`, with
    ``K_std_error`` [N·m/rad] per joint: 0 for a K taken from the config), their ratio and
    whether it is within :data:`VALIDATION_LIMIT`. The motor side is measured on the
    samples the fit uses (:func:`.motor_dynamics.sliding_samples`: |θ̇| ≥ ``min_speed`` and
    further than the stick margin from a slower tick): slower, the Coulomb friction is
    anything in [−f_c, f_c] (the motor sticks), which no model of it predicts, and the filter
    spreads that into the margin; those samples' error is reported apart ("motor_slow").
    On the xArm7 as init configures it the wrist joints' motor RMS was 9-27 % of their
    torque RMS over every sample, 0.7-1.1 x the noise over the fast ones. With ``truth``
    (states of a simulated log's true angles) also the link side against the true τ_sp
    ("link_vs_truth"), which separates model error from the encoders' noise in the measured
    torque. With ``series``, the predicted and measured torques are stored in it (Figure 14:
    "link" and "motor" -> {"measured", "predicted"} (N, n), and
    "t")."""
    tau_sp = V.tau_sp(K)
    if V.Y_link is not None:  # the regressor on wideband states, filtered (states.id_states)
        x = rig_fit.value if rig_fit is not None else x_link
        assert x is not None
        pred = V.Y_link @ x
    elif rig_fit is not None:
        pred = ld.predict_rig_torque(rig_fit, V.q[:, 0], V.dq[:, 0], V.ddq[:, 0])[:, None]
    else:
        assert x_link is not None
        pred = ld.predict_link_torque(robot, x_link, V.q, V.dq, V.ddq)
    out: dict[str, Any] = {}
    motor_pred = np.empty_like(tau_sp)
    defl = V.theta - V.q
    defl_rms = np.array(
        [np.sqrt(np.nanmean(defl[:, j] ** 2)) if np.isfinite(defl[:, j]).any() else 0.0
         for j in range(robot.n)]
    )  # fmt: skip
    Ts = float(np.median(np.diff(V.t)))
    floor = measured_torque_noise(robot, K, V.cutoff, Ts)
    link_expected, motor_expected = expected_validation_rms(
        robot, K, V.cutoff, Ts, K_std_error, defl_rms
    )
    for j, name in enumerate(robot.joint_names):
        pm = predict_motor_torque(V, K, j, motor_beta[j])
        motor_pred[:, j] = pm
        link = _errors(pred[:, j], tau_sp[:, j])
        link["noise_floor"] = float(floor[j])
        slow = np.logical_or(*sliding_samples(V, j, min_speed))  # NaN is neither
        motor = _errors(np.where(slow, np.nan, pm), V.tau_m[:, j])
        for e, expected in ((link, link_expected[j]), (motor, motor_expected[j])):
            e["expected_rms"] = float(expected)
            e["ratio"] = e["rms_error"] / float(expected) if expected > 0 else math.inf
            e["passed"] = not e["ratio"] > VALIDATION_LIMIT  # NaN (no sample) is not a failure
        motor["min_speed"] = min_speed
        motor["stick_margin_s"] = stick_margin(V.cutoff)
        out[name] = {
            "link": link,
            "motor": motor,
            "motor_slow": {**_errors(np.where(slow, pm, np.nan), V.tau_m[:, j]),
                           "n_samples": int(np.sum(slow))},
        }  # fmt: skip
        if truth is not None:
            out[name]["link_vs_truth"] = _errors(pred[:, j], truth.tau_sp(K)[:, j])
    if series is not None:
        series["t"] = V.t - V.t[0]
        series["link"] = {"measured": tau_sp, "predicted": pred}
        series["motor"] = {"measured": V.tau_m, "predicted": motor_pred}
    return out


def calibration_result(
    robot: SeaRobot, est: MountEstimate, *, source: str = ""
) -> SensorCalibrationResult:
    """A :class:`MountEstimate` as a result file: mount in the link frame (xyz + rpy)."""
    k = robot.sensor_names.index(est.sensor)
    acc = robot.config.accelerometers[k]
    link = robot.model.frames[robot.link_frame_id(acc.link)]
    M = pin.SE3(link.placement).inverse() * pin.SE3(est.R0, est.p0)
    names = list(est.names)
    bias_obs = [bool(est.observable[names.index(f"b_{a}")]) for a in "xyz"]
    return SensorCalibrationResult(
        sensor=est.sensor,
        joint=est.joint,
        link=acc.link,
        mode=est.mode,
        params={
            n: ParameterValue(float(est.value[i]), float(est.std_error[i]), bool(est.observable[i]))
            for i, n in enumerate(names)
        },
        mount_xyz=[float(v) for v in M.translation],
        mount_rpy=[float(v) for v in pin.rpy.matrixToRpy(M.rotation)],
        bias=[float(v) for v in est.bias],
        bias_observable=bias_obs,
        unobservable=list(est.unobservable),
        hint=est.hint,
        samples={"used": est.n_used, **est.extra["left_out"]},  # type: ignore[dict-item]
        rms_residual=[float(v) for v in est.rms_residual],
        cond=est.cond,
        source=source,
        date=utc_now(),
        fit_quality={
            "spec_rms": float(est.spec_rms),
            "ratio": [float(v) for v in est.spec_ratio],
            "limit": FIT_QUALITY_LIMIT,
            "passed": fit_quality_error(est) is None,
            "n_outliers": int(est.extra.get("n_outliers", 0)),  # type: ignore[call-overload]
        },
        warnings=list(est.warnings),
        needed_duration_s={
            n: float(v)
            for n, v in est.extra.get("needed_duration_s", {}).items()  # type: ignore[attr-defined]
        },
    )


#: A calibration whose residual RMS exceeds this multiple of the spec's is refused.
FIT_QUALITY_LIMIT = 3.0


def fit_quality_error(est: MountEstimate, limit: float = FIT_QUALITY_LIMIT) -> str | None:
    """None when the residual RMS of every axis is within ``limit`` x what the sensor's spec
    explains, else the message naming the likely causes."""
    ratio = np.asarray(est.spec_ratio, float)
    if np.all(ratio <= limit):
        return None
    axes = ", ".join(f"{a} {r:.1f}x" for a, r in zip("xyz", ratio, strict=True))
    return (
        f"calibration of '{est.sensor}' does not fit: residual RMS per axis "
        f"{np.array2string(est.rms_residual, precision=4)} m/s² is {axes} what the spec "
        f"explains ({est.spec_rms:.3g} m/s²; limit {limit:g}x). Likely causes: a wrong "
        "`link` or `joint` for the sensor in the config; a URDF frame that differs from the "
        "real one; the sensor's filter (bandwidth, filter_order) or latency differing from "
        "the config's; "
        "timing between the encoder and the accelerometer. The result file records the "
        "ratio; --force accepts the fit anyway"
    )


def gyro_result(est: GyroEstimate, limit: float = FIT_QUALITY_LIMIT) -> dict[str, Any]:
    """The ``gyro`` section of a sensor's result file: the bias [rad/s] with its standard
    error, the residual against the spec with the accelerometer's mount rotation (``passed``:
    every axis within ``limit`` x the spec), and the rotation the gyro alone would prefer
    [rad] (None where this motion cannot see it)."""

    def floats(v: FloatArray) -> list[float | None]:
        return [float(x) if np.isfinite(x) else None for x in v]

    return {
        "bias": [float(v) for v in est.bias],
        "std_error": [float(v) for v in est.std_error],
        "rms_residual": [float(v) for v in est.rms_residual],
        "fit_quality": {
            "spec_rms": float(est.spec_rms),
            "ratio": [float(v) for v in est.spec_ratio],
            "limit": limit,
            "passed": bool(np.all(est.spec_ratio <= limit)),
        },
        "rotation_offset": floats(est.rotation_offset),
        "rotation_offset_std_error": floats(est.rotation_offset_se),
        "samples": {"used": est.n_used, **est.left_out},
    }


def gyro_fit_error(est: GyroEstimate, limit: float = FIT_QUALITY_LIMIT) -> str | None:
    """None when the gyro's residual with its accelerometer's mount rotation is within
    ``limit`` x its spec on every axis, else the message naming the likely causes."""
    ratio = np.asarray(est.spec_ratio, float)
    if np.all(ratio <= limit):
        return None
    axes = ", ".join(f"{a} {r:.1f}x" for a, r in zip("xyz", ratio, strict=True))
    return (
        f"gyro of '{est.sensor}' does not fit its accelerometer's mount: residual RMS per axis "
        f"{np.array2string(est.rms_residual, precision=4)} rad/s is {axes} what the spec "
        f"explains ({est.spec_rms:.3g} rad/s; limit {limit:g}x). Likely causes: the gyro's "
        "axes are not the accelerometer's (another orientation on the board: rotation the "
        f"gyro prefers {np.array2string(np.degrees(est.rotation_offset), precision=2)} deg), "
        "its units (deg/s logged as rad/s), its filter or latency differing from the config's"
    )


def calibrate_sensor(
    robot: SeaRobot, log: SeaLog, sensor: str, *, source: str = "", **kw: Any
) -> tuple[MountEstimate, SensorCalibrationResult, GyroEstimate | None]:
    """:func:`calibrate_accelerometer` and its result file contents; for an IMU with a gyro
    and gyro columns in the log, :func:`calibrate_gyro` too, with the accelerometer's
    calibrated mount rotation (the result's ``gyro`` section)."""
    est = calibrate_accelerometer(robot, log, sensor, **kw)
    res = calibration_result(robot, est, source=source)
    k = robot.sensor_names.index(sensor)
    has_gyro = robot.config.accelerometers[k].gyro is not None
    if not (has_gyro and log.gyro is not None and np.isfinite(log.gyro[:, k]).any()):
        return est, res, None
    g = calibrate_gyro(robot, log, sensor, R0=est.R0)
    return est, replace(res, gyro=gyro_result(g)), g
