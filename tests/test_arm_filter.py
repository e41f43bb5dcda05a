"""The arm filter: whole-tree measurement model, equality with the bank on one joint,
masking, SPD covariance, NIS, the RTS smoother, settings and the command line."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from filterpy.kalman import rts_smoother
from hypothesis import given, settings
from hypothesis import strategies as st
from pinocchio_reference import specific_force as pinocchio_specific_force

from sea_multilink import SeaRobot
from sea_multilink.cli import main
from sea_multilink.errors import InputError
from sea_multilink.estimation import kernels
from sea_multilink.estimation.estimator import (
    EstimatorSettings,
    OnlineEstimator,
    estimate_log,
    measurements_of,
)
from sea_multilink.estimation.tuning import with_matched_observers
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.log import write_log
from sea_multilink.sensors.accel_model import SensorGeometry, TreeAccelModel

ROBOTS = ("paper_rig", "arm3", "panda")
_ARM3 = SeaRobot.from_yaml("arm3")


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _pinocchio_reference(robot: SeaRobot, x: np.ndarray, bias: np.ndarray):
    """h and H of every sensor from Pinocchio's kinematic derivatives (LOCAL frame):
    f = a + ω × v - Rᵀ g, ∂f/∂q̈ = J_v, ∂f/∂q̇ = ∂a/∂q̇ + [ω]× J_v - [v]× J_ω,
    ∂f/∂q = ∂a/∂q + [ω]× ∂v/∂q - [v]× ∂ω/∂q - [Rᵀ g]× J_ω."""
    model, data, n = robot.model, robot.model.createData(), robot.n
    q, dq, ddq = (np.ascontiguousarray(x[:, c]) for c in range(3))
    pin.computeForwardKinematicsDerivatives(model, data, q, dq, ddq)
    g = model.gravity.linear
    m = len(robot.sensor_frame_ids)
    h, H = np.empty((m, 3)), np.empty((m, 3, 3, n))
    for k, fid in enumerate(robot.sensor_frame_ids):
        R = pin.updateFramePlacement(model, data, fid).rotation
        vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL)
        v, w = vel.linear, vel.angular
        a = pin.getFrameAcceleration(model, data, fid, pin.LOCAL).linear
        h[k] = a + np.cross(w, v) - R.T @ g + bias[k]
        dv_dq, da_dq, da_dv, J = (
            np.reshape(M, (6, n))
            for M in pin.getFrameAccelerationDerivatives(model, data, fid, pin.LOCAL)
        )
        H[k, :, 2] = J[:3]
        H[k, :, 1] = da_dv[:3] + _skew(w) @ J[:3] - _skew(v) @ J[3:]
        H[k, :, 0] = (
            da_dq[:3] + _skew(w) @ dv_dq[:3] - _skew(v) @ dv_dq[3:] - _skew(R.T @ g) @ J[3:]
        )
    return h, H


@pytest.mark.parametrize("name", ROBOTS)
def test_tree_model_against_pinocchio_and_finite_differences(name):
    """The compiled whole-tree model (value and Jacobian) equals Pinocchio's frame kinematics
    and kinematic derivatives, and its Jacobian equals central differences of its value. The
    Panda (example-robot-data's URDF) and arm3 have rotated joint origins."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    geom = SensorGeometry.from_robot(robot)
    tree = TreeAccelModel(robot, geom)
    rng = np.random.default_rng(3)
    for _ in range(3):
        x = rng.normal(size=(robot.n, 3)) * [1.0, 2.0, 5.0]
        h, H = (a.copy() for a in tree.evaluate(x))
        np.testing.assert_allclose(
            h - geom.bias, pinocchio_specific_force(robot, x[:, 0], x[:, 1], x[:, 2]), atol=1e-12
        )
        h_ref, H_ref = _pinocchio_reference(robot, x, geom.bias)
        np.testing.assert_allclose(h, h_ref, atol=1e-12)
        np.testing.assert_allclose(H, H_ref, atol=1e-11)
        eps = 1e-6
        for j in range(robot.n):
            for c in range(3):
                xp, xm = x.copy(), x.copy()
                xp[j, c] += eps
                xm[j, c] -= eps
                hp = tree.evaluate(xp)[0].copy()
                fd = (hp - tree.evaluate(xm)[0]) / (2 * eps)
                np.testing.assert_allclose(
                    H[:, :, c, j], fd, atol=2e-7 * max(1.0, np.abs(fd).max())
                )
    # a joint does not move the sensors upstream of it
    if name == "arm3":
        assert np.all(H[0, :, :, 1:] == 0.0)
        assert np.abs(H[2, :, :, 0]).max() > 0.1  # the elbow's sensor sees the base yaw


@pytest.fixture(scope="module")
def rig_log():
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    return robot, run_scenario(robot, excitation(robot, duration=1.0), seed=1).log


def test_arm_filter_equals_the_bank_on_one_joint(rig_log):
    """One joint: the arm filter with fixed jerk densities is the paper's filter (to
    rounding). With the innovation-matched densities (the default) it is not: the bank keeps
    its σ², so the two differ (and its mean NIS moves towards the χ²'s dof)."""
    robot, log = rig_log
    bank = estimate_log(robot, log, EstimatorSettings.from_config(robot, filter="joint"))
    fixed = EstimatorSettings.from_config(robot, filter="arm", jerk_psd_window=0.0)
    arm = estimate_log(robot, log, fixed)
    for name in ("q", "dq", "ddq", "tau_de", "nis"):
        scale = max(1.0, float(np.abs(bank[name]).max()))
        np.testing.assert_allclose(arm[name], bank[name], rtol=0, atol=1e-10 * scale)
    assert np.array_equal(arm.rejected, bank.rejected)
    matched = estimate_log(robot, log, EstimatorSettings.from_config(robot, filter="arm"))
    assert EstimatorSettings.from_config(robot, filter="arm").jerk_psd_window == 0.01
    assert np.abs(matched["ddq"] - bank["ddq"]).max() > 1e-3 * np.abs(bank["ddq"]).max()
    dof = float(np.mean(np.isfinite(log.q).sum(axis=1) + np.isfinite(log.acc).sum(axis=(1, 2))))
    assert abs(np.mean(matched["nis"]) - dof) < abs(np.mean(bank["nis"]) - dof)


@pytest.fixture(scope="module")
def arm3_log():
    robot = SeaRobot.from_yaml("arm3")
    return robot, run_scenario(robot, excitation(robot, duration=0.6), seed=2).log


def test_arm_filter_masks_as_the_bank(arm3_log):
    """Missing, non-finite and saturated samples are left out and counted as by the bank;
    a tick without any measurement keeps the prediction; the state stays finite."""
    robot, log = arm3_log
    counts = []
    for kind in ("joint", "arm"):
        est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter=kind))
        at = measurements_of(log)
        for k in range(200):
            meas = at(k)
            if k == 50:
                meas.acc[0, 1] = np.inf
                # at the range (saturated), not beyond 1.5 x range (that is gated)
                meas.acc[1, 2] = 1.2 * robot.config.accelerometers[1].range
                meas.q[2] = np.nan
            est.step(meas)
        counts.append((est.rejected.copy(), est.saturated.copy()))
    np.testing.assert_array_equal(counts[0][0], counts[1][0])
    np.testing.assert_array_equal(counts[0][1], counts[1][1])
    assert counts[1][0].sum() == 2 and counts[1][1].sum() == 1
    arm = est.arm
    assert arm is not None
    x_before = arm.x.copy()
    meas = at(200)
    meas.q[:], meas.acc[:] = np.nan, np.nan
    est.step(meas)
    np.testing.assert_allclose(
        arm.x.ravel(), arm.A @ x_before.ravel(), rtol=1e-12, atol=1e-12
    )  # prediction only
    assert np.isfinite(arm.x).all() and np.isfinite(arm.P).all()


@settings(max_examples=10, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    drop=st.floats(0.0, 0.9),
    scale=st.floats(0.1, 10.0),
)
def test_arm_covariance_stays_symmetric_positive_definite(seed, drop, scale):
    """Random readings (any scale) with random dropouts: P stays SPD, NIS ≥ 0."""
    robot = _ARM3
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm"))
    rng = np.random.default_rng(seed)
    from sea_multilink.measurement import Measurement

    n, k = robot.n, len(robot.sensor_names)
    for _ in range(20):
        acc = rng.normal(scale=scale, size=(k, 3)) + np.array([0.0, 0.0, 9.81])
        acc[rng.random(k) < drop] = np.nan
        q = rng.normal(scale=0.01 * scale, size=n)
        q[rng.random(n) < drop] = np.nan
        est.step(Measurement(0.0, q, np.zeros(n), acc, np.zeros(n)))
        P = est.arm.P
        np.testing.assert_array_equal(P, P.T)
        # positive definite (a property that diagonal scaling keeps): P spans 1e-9 rad² to
        # 1e6 (rad/s³)², so judge it on the unit-diagonal scaling, as Cholesky does
        d = np.sqrt(np.diag(P))
        assert np.linalg.eigvalsh(P / np.outer(d, d)).min() > 1e-12
        assert np.all(est.out.nis >= 0) and np.all(est.arm.nis_accel >= 0)


def test_nis_per_sensor_and_per_joint(arm3_log):
    """NIS of each group = νᵀ S_gg⁻¹ ν with S = H P⁻ Hᵀ + R recomputed here with numpy."""
    robot, log = arm3_log
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm"))
    at = measurements_of(log)
    for k in range(30):
        est.step(at(k))
    arm = est.arm
    arm.predict()
    est._measurements(at(30))
    P_prior = arm.P.copy()
    arm.correct(est._z, est._used)
    used = est._used.ravel()
    H = arm._H.reshape(-1, 4 * robot.n)[used]
    S = H @ P_prior @ H.T + np.diag(arm.R.ravel()[used])
    nu = (est._z - arm._h).ravel()[used]
    joint_of = np.repeat(np.arange(robot.n), est.m)[used]
    for j in range(robot.n):
        e = joint_of == j
        assert arm.nis[j] == pytest.approx(nu[e] @ np.linalg.solve(S[np.ix_(e, e)], nu[e]))
    enc = np.zeros((robot.n, est.m), bool)
    enc[:, 0] = True
    e = enc.ravel()[used]
    first = np.flatnonzero(e)[0]
    assert arm.nis_encoder[0] == pytest.approx(nu[first] ** 2 / S[first, first])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sequential_joseph_update_equals_the_batch_form(seed):
    """The kernel processes the entries one scalar Joseph step at a time; with a diagonal R
    that equals the batch update K = P Hᵀ S⁻¹, P⁺ = (I - K H) P (I - K H)ᵀ + K R Kᵀ (numpy,
    here) for any SPD P and any sparse H: a Panda-sized filter (7 joints, 28 states), an
    encoder and a 3-axis sensor per joint whose rows see only the upstream joints' (q, q̇, q̈),
    entries dropped at random, P spanning 12 orders of magnitude as the filter's does."""
    rng = np.random.default_rng(seed)
    n, m = 7, 4
    N = 4 * n
    scale = np.tile([1e-3, 1e-1, 1e1, 1e3], n)
    B = rng.normal(size=(N, N))
    P = np.outer(scale, scale) * (B @ B.T / N + 0.1 * np.eye(N))
    H = np.zeros((n, m, N))
    for j in range(n):
        H[j, 0, 4 * j] = 1.0
        for i in range(j + 1):
            H[j, 1:, 4 * i : 4 * i + 3] = rng.normal(size=(3, 3)) / scale[4 * i : 4 * i + 3]
    x = rng.normal(size=N) * scale
    h = rng.normal(size=(n, m))
    z = h + rng.normal(size=(n, m)) * 0.1
    R = rng.uniform(1e-6, 1e-2, size=(n, m))
    used = rng.random((n, m)) > 0.2
    row_joint = np.repeat(np.arange(n), m)
    group = np.full((n, m), -1, dtype=np.int64)
    group[:, 0] = np.arange(n)
    group[:, 1:] = (n + np.arange(n))[:, None]
    x_out, P_out = np.zeros(N), np.zeros((N, N))
    nis, nis_groups = np.zeros(n), np.zeros(2 * n)
    n_entries = kernels.joseph_update(
        x, P, z, h, H, used, R, row_joint, group.ravel(), 2 * n, x_out, P_out, nis, nis_groups
    )
    assert n_entries == used.sum()
    Hs = H.reshape(-1, N)[used.ravel()]
    Rs = np.diag(R.ravel()[used.ravel()])
    S = Hs @ P @ Hs.T + Rs
    K = np.linalg.solve(S, Hs @ P).T
    nu = (z - h).ravel()[used.ravel()]
    IKH = np.eye(N) - K @ Hs
    P_ref = IKH @ P @ IKH.T + K @ Rs @ K.T
    np.testing.assert_allclose(x_out / scale, (x + K @ nu) / scale, rtol=1e-8, atol=1e-9)
    unit = np.outer(scale, scale)
    np.testing.assert_allclose(P_out / unit, 0.5 * (P_ref + P_ref.T) / unit, atol=1e-9)
    np.testing.assert_array_equal(P_out, P_out.T)
    for j in range(n):
        e = row_joint[used.ravel()] == j
        assert nis[j] == pytest.approx(nu[e] @ np.linalg.solve(S[np.ix_(e, e)], nu[e]))
    # each sensor's NIS with its marginal S, from the kernel's S blocks within a row only
    for g in range(2 * n):
        e = group.ravel()[used.ravel()] == g
        want = nu[e] @ np.linalg.solve(S[np.ix_(e, e)], nu[e]) if e.any() else 0.0
        assert nis_groups[g] == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_joseph_update_against_numpy(arm3_log):
    """x⁺ = x + K ν, P⁺ = (I - K H) P (I - K H)ᵀ + K R Kᵀ with K = P Hᵀ S⁻¹, recomputed
    here with numpy's dense algebra, on a tick with every entry and one with a dropout."""
    robot, log = arm3_log
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm"))
    at = measurements_of(log)
    for k in range(40):
        est.step(at(k))
    arm = est.arm
    for drop in (False, True):
        meas = at(40 + drop)
        if drop:
            meas.acc[1] = np.nan
        arm.predict()
        est._measurements(meas)
        x_prior, P_prior = arm.x.ravel().copy(), arm.P.copy()
        x_post, P_post = arm.correct(est._z, est._used)
        used = est._used.ravel()
        H = arm._H.reshape(-1, 4 * robot.n)[used]
        R = np.diag(arm.R.ravel()[used])
        S = H @ P_prior @ H.T + R
        K = np.linalg.solve(S, H @ P_prior).T
        nu = (est._z - arm._h).ravel()[used]
        IKH = np.eye(4 * robot.n) - K @ H
        P_ref = IKH @ P_prior @ IKH.T + K @ R @ K.T
        np.testing.assert_allclose(x_post.ravel(), x_prior + K @ nu, rtol=1e-9, atol=1e-12)
        scale = np.sqrt(np.outer(np.diag(P_prior), np.diag(P_prior)))
        np.testing.assert_allclose(P_post / scale, 0.5 * (P_ref + P_ref.T) / scale, atol=1e-9)
        arm.commit(x_post, P_post)


def test_rts_smoother_against_filterpy(rig_log):
    """The smoother's means equal filterpy's rts_smoother over the same forward pass, with
    the process noise that each tick's prediction used (the innovation-matched scaling makes
    it change from tick to tick)."""
    robot, log = rig_log
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm"), record=True)
    arm = est.arm
    xs, Ps, Qs, scales = [], [], [], []
    at = measurements_of(log)
    for k in range(400):
        est.step(at(k))
        xs.append(arm.x.ravel().copy())
        Ps.append(arm.P.copy())
        scales.append(arm.jerk_scale.copy())
        # filterpy predicts k -> k + 1 with Qs[k]: the Q this tick's update left for the next
        Qs.append(scipy.linalg.block_diag(*arm._Q_blocks))
    N = len(xs)
    assert np.ptp(np.log10(scales[50:])) > 0.5  # the scale moved by more than half a decade
    ref, _, _, _ = rts_smoother(np.array(xs), np.array(Ps), [arm.A] * N, Qs)
    got = arm.smooth().reshape(N, -1)
    scale = np.abs(ref).max(axis=0)
    np.testing.assert_allclose(got / scale, ref / scale, atol=1e-8)


def test_checkpointed_smoother_equals_one_block_and_smooths_segments_apart(arm3_log):
    """The smoother replays blocks from checkpoints: any block size gives the numbers of one
    block over the whole pass (to rounding), keeps one checkpoint per block and no
    covariance per tick, and a restart mid-log (encoders gated for > 0.1 s) starts a segment
    smoothed on its own, so the output still has one row per tick."""
    robot, log = arm3_log
    at = measurements_of(log)
    settings = EstimatorSettings.from_config(robot, filter="arm")
    runs, forward = {}, []
    for block in (37, 100_000):
        est = OnlineEstimator(robot, settings, record=True)
        est.arm.block = block
        forward = []
        for k in range(240):
            meas = at(k)
            if 100 <= k < 160:  # an encoder glitch of 0.12 s: gated, then a restart
                meas.q[:] = 1e4
            est.step(meas)
            forward.append(est.arm.x.copy())
        runs[block] = est.arm.smooth()
        np.testing.assert_array_equal(est.arm.x, forward[-1])  # the state is restored
        segments = est.arm._segments
        lengths = np.diff([*segments, 240])
        assert len(est.arm._checkpoints) == sum(-(-int(n) // block) for n in lengths)
    assert est.restarts == 1 and len(segments) == 2
    a, b = runs[37], runs[100_000]
    assert a.shape == (240, robot.n, 4) and np.isfinite(a).all()
    scale = np.abs(b).max(axis=0)
    np.testing.assert_allclose(a / scale, b / scale, rtol=0, atol=1e-12)
    restart = segments[1]
    for k in (restart - 1, 239):  # the end of each segment: the forward posterior itself
        np.testing.assert_allclose(a[k], forward[k], rtol=0, atol=1e-12)
    assert np.abs(a[restart - 20] - forward[restart - 20]).max() > 1e-6  # smoothed inside


def test_estimate_log_smooths_a_log_with_a_restart(arm3_log):
    """A log whose encoders glitch long enough to restart the filter: every column keeps one
    row per tick (the smoother used to return the last segment only, and DE's recomputation
    refused the shapes)."""
    robot, log = arm3_log
    q = log.q.copy()
    log.q[100:160] = 1e4
    settings = EstimatorSettings.from_config(robot, filter="arm")
    try:
        s = estimate_log(robot, log, settings, smooth=True)
    finally:
        log.q[:] = q
    assert s.restarts == 1
    for name in ("q", "dq", "ddq", "tau_de", "tau_mob"):
        assert s[name].shape == (log.n_ticks, robot.n) and np.isfinite(s[name]).all()


def test_smoothing_beats_the_forward_pass(arm3_log):
    """Zero lag: the smoothed q̈ and DE are closer to the truth than the causal ones on every
    joint (arm3's config: jerk_psd 1e6; with 2e5 the elbow's smoothed DE was worse on this
    fast excitation, docs/estimation.md)."""
    robot, log = arm3_log
    s = EstimatorSettings.from_config(robot, filter="arm")
    fwd = estimate_log(robot, log, s)
    smo = estimate_log(robot, log, s, smooth=True)
    truth = log.truth
    for attr, ref in (("ddq", truth.ddq), ("tau_de", truth.tau_ext)):
        e_f = np.sqrt(np.mean((fwd[attr] - ref) ** 2, axis=0))
        e_s = np.sqrt(np.mean((smo[attr] - ref) ** 2, axis=0))
        assert np.all(e_s < 0.9 * e_f), (attr, e_f, e_s)
    np.testing.assert_array_equal(smo["tau_mob"], fwd["tau_mob"])  # causal columns unchanged


def test_matched_observers_equal_a_rerun(arm3_log):
    """with_matched_observers gives the numbers of rerunning the estimator at those gains."""
    robot, log = arm3_log
    est = estimate_log(robot, log, EstimatorSettings.from_config(robot, filter="joint"))
    matched, text = with_matched_observers(robot, log, est)
    assert "matched to DE's noise" in text
    gains = [float(v) for v in text.split("[")[1].split("]")[0].split(",")]
    cut = [float(v) for v in text.split("[")[2].split("]")[0].split(",")]
    rerun = estimate_log(
        robot, log,
        EstimatorSettings.from_config(robot, filter="joint", mob_gain=gains, rtob_cutoff=cut),
    )  # fmt: skip
    # the gains are printed rounded to 0.1: equal up to what that rounding changes
    np.testing.assert_allclose(matched["tau_mob"], rerun["tau_mob"], atol=0.05)
    np.testing.assert_array_equal(matched["tau_de"], est["tau_de"])


def test_filter_setting_is_checked():
    robot = SeaRobot.from_yaml("arm3")
    with pytest.raises(InputError, match="filter"):
        EstimatorSettings.from_config(robot, filter="kalman")
    # the key as the user wrote it, not pydantic's union member ("jerk_psd.constrained-float")
    with pytest.raises(InputError, match=r"^estimation setting jerk_psd: value -1.0 is not") as e:
        EstimatorSettings.from_config(robot, jerk_psd=-1.0)
    assert "constrained" not in str(e.value) and "more problem" not in str(e.value)
    with pytest.raises(InputError, match="smoothing needs the arm filter"):
        OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="joint"), record=True)


def test_cli_estimate_with_the_arm_smoother(arm3_log, tmp_path, capsys):
    _, log = arm3_log
    log_path = tmp_path / "log.csv"
    write_log(log_path, log, meta={"config": "arm3"})
    out = tmp_path / "est.csv"
    args = ["estimate", "arm3", str(log_path), "--out", str(out), "--quiet"]
    assert main([*args, "--filter", "arm", "--smooth"]) == 0
    text = capsys.readouterr().out
    assert "filter arm + RTS smoother" in text and "matched to DE's noise" in text
    assert main(["evaluate", str(out), str(log_path)]) == 0
    assert main([*args, "--filter", "joint", "--smooth", "--force"]) != 0  # a clear error
    assert "smoothing needs the arm filter" in capsys.readouterr().err
