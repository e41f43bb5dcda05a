"""The estimator's fused compiled ticks equal the composition of the pieces they call.

`JointEKFBank.tick` (kernels.bank_tick) runs prediction, the offsets, the measurement rows and
the correction in one compiled call; `kernels.outputs_tick` derives what the torque
estimators are fed. Each is checked here against the pieces' own public entry points, step by
step, on an arm whose downstream joints take their offsets from upstream sensors (measured
mode, two sweeps), with dropped accelerometer samples and a missing encoder sample.
"""

from __future__ import annotations

import numpy as np
import pytest

from sea_multilink import SeaRobot
from sea_multilink.estimation import kernels
from sea_multilink.estimation.differentiation import DifferentiationFilter
from sea_multilink.estimation.ekf import JointEKFBank
from sea_multilink.estimation.estimator import (
    EstimatorSettings,
    OnlineEstimator,
    measurements_of,
)
from sea_multilink.estimation.offsets import OffsetPropagator
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.sensors.accel_model import SensorGeometry


@pytest.fixture(scope="module")
def arm3_log():
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=0.6)).log
    acc = log.acc.copy()
    acc[50:60, 1] = np.nan  # a dropout of the shoulder's sensor
    q = log.q.copy()
    q[120, 2] = np.nan  # one missing elbow encoder sample
    return robot, log, acc, q


def test_bank_tick_equals_its_pieces(arm3_log):
    robot, log, acc, q = arm3_log
    n, k = robot.n, len(robot.sensor_names)
    geom = SensorGeometry.from_robot(robot)
    col = np.ones(k, dtype=np.int64)  # one sensor per joint on arm3: columns 1..3
    m = 4
    R = np.full((n, m), 4e-4)
    R[:, 0] = 1e-9
    sat = np.full((k, 3), 1e9)
    P0 = np.tile(np.diag([1e-9, 1e-2, 1.0, 1e2]), (n, 1, 1))
    x0 = np.zeros((n, 4))
    x0[:, 0] = log.q[0]
    psd = np.full(n, 2e5)
    fused, ref = (JointEKFBank(robot.config.Ts, psd, R, x0, P0) for _ in range(2))
    off_fused, off_ref = (OffsetPropagator(robot, geom, "measured") for _ in range(2))
    tree = off_fused.kernel_args
    Phi, group = np.eye(4)[None], np.zeros(k, dtype=np.int64)  # no delay
    geometry = (
        geom.joint, col, geom.axis, geom.p0, geom.R0, geom.bias, Phi, group,
        np.zeros(n, dtype=np.int64), np.zeros((3, n, 3)),
    )  # fmt: skip
    z, used = np.zeros((n, m)), np.zeros((n, m), dtype=bool)
    h1, H1, h2, H2 = np.zeros((n, m)), np.zeros((n, m, 4)), np.zeros((n, m)), np.zeros((n, m, 4))
    for H in (H1, H2):
        H[:, 0, 0] = 1.0
    rejected, saturated = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    sweeps = 2
    for t in range(log.n_ticks):
        kernels.assemble(q[t], acc[t], geom.joint, col, sat, z, used, rejected, saturated)
        assert fused.tick(sweeps, tree, geometry, acc[t], z, used, h1, H1)
        ref.predict()
        prior = ref.x.copy()
        states = prior
        for _ in range(sweeps):
            off_ref.update_from_states(states, acc[t])
            kernels.measurement_rows(
                geom.joint, col, geom.axis, geom.p0, geom.R0, geom.bias, prior, off_ref.w_P,
                off_ref.dw_P, off_ref.a_P, h2, H2, Phi, group,
            )  # fmt: skip
            states, P = ref.correction(z, h2, H2, used)
        ref.commit(states, P)
        np.testing.assert_allclose(fused.x, ref.x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(fused.P, ref.P, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(fused.n_used, ref.n_used)
        np.testing.assert_allclose(fused.nis, ref.nis, rtol=1e-10, atol=1e-12)
    assert rejected[2] == 1 and used.sum() > n  # the masks took part


def test_bank_tick_keeps_the_prior_on_a_non_finite_posterior(arm3_log):
    robot, log, _, _ = arm3_log
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="joint"))
    at = measurements_of(log)
    est.step(at(0))
    before = est.ekf.x.copy()
    est.geometry.bias[0, 0] = np.nan  # a broken sensor model: joint 0's posterior is NaN
    est.step(at(1))
    np.testing.assert_array_equal(est.rejected, 1)  # counted on every joint
    prior = np.einsum("iab,ib->ia", est.ekf.A, before)
    np.testing.assert_allclose(est.ekf.x, prior, rtol=1e-14, atol=0)  # the prior, finite


def test_the_measurement_layout_says_whether_anything_was_used():
    """assemble and gyro_entries return used.any() of what they filled (the estimator's
    "nothing measured this tick", once numpy's any()): nothing finite, a saturated axis
    alone and a NaN row ("no sample") use nothing; one finite encoder or axis does."""
    n, m = 2, 7
    joint, col = np.array([0, 1]), np.array([1, 1])
    sat = np.full((2, 3), 10.0)
    cases = [
        (np.full(n, np.nan), np.full((2, 3), np.nan), False),
        (np.full(n, np.nan), np.array([[np.nan] * 3, [np.nan, np.inf, 11.0]]), False),
        (np.array([np.nan, 0.1]), np.full((2, 3), np.nan), True),
        (np.full(n, np.nan), np.array([[np.nan] * 3, [np.nan, 1.0, 11.0]]), True),
    ]
    for q, acc, want in cases:
        z, used = np.zeros((n, m)), np.zeros((n, m), dtype=bool)
        counts = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        assert kernels.assemble(q, acc, joint, col, sat, z, used, *counts) is want
        assert used.any() == want
        # the gyros' columns 4:7 of the same rows, from the readings of sensors 1 and 0
        gyro_used = kernels.gyro_entries(
            acc, np.array([1, 0]), joint, col + 3, sat, z, used, *counts
        )
        assert gyro_used is bool((np.abs(acc[::-1]) < 10.0).any())  # finite, not saturated
        assert used[:, 4:].any() == gyro_used


def test_outputs_tick_holds_theta_and_falls_back_to_the_filter(arm3_log):
    robot, log, _, _ = arm3_log
    n = robot.n
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="joint"))
    ref = DifferentiationFilter(robot.config.Ts, est.settings.velocity_cutoff, n)
    at = measurements_of(log)
    theta_held = None
    for t in range(60):
        meas = at(t)
        if t == 40:
            meas.theta[1] = np.nan  # θ missing: the last good one is held
            meas.q[0] = np.nan  # q missing: the filter's q̂ feeds the observers
        out = est.step(meas)
        q_obs = np.where(np.isfinite(meas.q), meas.q, out.q)
        np.testing.assert_array_equal(est.observer_q, q_obs)
        _, dq, ddq = ref.step(q_obs)
        np.testing.assert_allclose(out.dq_diff, dq, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out.ddq_diff, ddq, rtol=0, atol=1e-9)
        if t == 40:
            assert est.theta_held[1] == theta_held[1]
            assert out.q[0] == est.observer_q[0]
        theta_held = est.theta_held.copy()
        np.testing.assert_array_equal(out.q, est.filter_state[:, 0])


def test_arm_tick_equals_its_pieces(arm3_log):
    robot, log, acc, q = arm3_log
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm"))
    arm = est.arm
    twin = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm")).arm
    at = measurements_of(log)
    for t in range(log.n_ticks):
        meas = at(t)
        meas.acc[:], meas.q[:] = acc[t], q[t]
        if t == 200:
            meas.acc[:], meas.q[:] = np.nan, np.nan  # nothing measured: the prediction
        est.step(meas)  # the compiled tick (kernels.arm_tick)
        if t == 0:  # the twin starts from the estimator's first posterior
            twin.x[:], twin.P[:] = arm.x, arm.P
            twin._set_scale(arm._adapt.copy())  # and its process-noise scaling
            continue
        twin.predict()
        x, P = twin.correct(est._z, est._used)
        twin.commit(x, P)
        # and the innovation-matched jerk density for the next tick (estimation.jerk_psd_window)
        kernels.match_process_noise(
            twin.nis, twin.n_used, twin._Q0_blocks, twin._Q_blocks, twin._adapt, twin._adapt_gain
        )
        np.testing.assert_allclose(arm.jerk_scale, twin.jerk_scale, rtol=1e-12)
        np.testing.assert_allclose(arm.x, twin.x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(arm.P, twin.P, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(arm.nis_accel, twin.nis_accel, rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(arm.n_used, twin.n_used)
    assert est.rejected.sum() > 0 and np.isfinite(arm.P).all()


def test_a_deep_copy_of_the_arm_filter_runs_on_its_own_buffers(arm3_log):
    """The arm filter's arrays are views of two packed buffers, which the compiled tick
    writes; a deep copy of a numpy view is a new array, so a copied estimator (the loop
    analysis linearises a deep copy of the controller) kept states that its tick no longer
    updated: arm3's linearised force loop came out unstable. A copy made mid-run now steps as
    the original does, its outputs are its filter's own arrays, and the original is untouched."""
    import copy

    robot, log, acc, q = arm3_log
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm"))
    at = measurements_of(log)
    for t in range(50):
        meas = at(t)
        meas.acc[:], meas.q[:] = acc[t], q[t]
        est.step(meas)
    twin = copy.deepcopy(est)
    assert twin.out.nis is twin.arm.nis and twin.filter_state is twin.arm.x
    assert not np.shares_memory(twin.arm.x, est.arm.x)
    before = est.arm.x.copy()
    for t in range(50, 120):
        meas = at(t)
        meas.acc[:], meas.q[:] = acc[t], q[t]
        twin.step(meas)
        if t == 50:
            np.testing.assert_array_equal(est.arm.x, before)  # the original did not move
    for t in range(50, 120):
        meas = at(t)
        meas.acc[:], meas.q[:] = acc[t], q[t]
        est.step(meas)
    np.testing.assert_array_equal(twin.arm.x, est.arm.x)
    np.testing.assert_array_equal(twin.out.nis, est.out.nis)
