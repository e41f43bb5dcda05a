"""The joint EKF bank: discretisation, agreement with filterpy, robustness to bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from filterpy.kalman import ExtendedKalmanFilter
from hypothesis import given, settings
from hypothesis import strategies as st
from pinocchio_reference import specific_force as pinocchio_specific_force

from sea_multilink import SeaRobot
from sea_multilink.estimation.ekf import discretise
from sea_multilink.estimation.estimator import EstimatorSettings, OnlineEstimator, measurements_of
from sea_multilink.estimation.offsets import OffsetPropagator
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.sensors.accel_model import SensorGeometry, predict_specific_force


def test_discretisation_is_exact():
    """A = expm(F Ts) (Eq. 23) and Q = ∫ e^{Fτ} G σ² Gᵀ e^{Fᵀτ} dτ (Eq. 27) by quadrature."""
    Ts, psd = 0.002, 3.0e5
    A, Q = discretise(Ts, psd)
    F = np.diag(np.ones(3), 1)
    np.testing.assert_allclose(A, scipy.linalg.expm(F * Ts), atol=1e-15)
    GG = np.zeros((4, 4))
    GG[3, 3] = psd

    def integrand(tau: float) -> np.ndarray:
        E = scipy.linalg.expm(F * tau)
        return E @ GG @ E.T

    Q_ref, _ = scipy.integrate.quad_vec(integrand, 0.0, Ts, epsabs=1e-30, epsrel=1e-12)
    np.testing.assert_allclose(Q, Q_ref, rtol=1e-9, atol=1e-30)
    assert np.all(np.linalg.eigvalsh(Q) > 0)


@pytest.fixture(scope="module")
def arm_log():
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    return robot, run_scenario(robot, excitation(robot, duration=1.0)).log


def _filterpy_reference(robot, log, settings: EstimatorSettings, ticks: int):
    """Joints filtered one by one, base to tip, each by filterpy's ExtendedKalmanFilter,
    each seeing its upstream joints' posteriors of this tick. Built from public pieces only:
    the model from the config (A, Q by :func:`discretise`; R from the encoder step and the
    accelerometers' noise and resolution; z = [q_j, the specific force of each sensor on link
    j]), h by :func:`predict_specific_force` with an :class:`OffsetPropagator` of its own.
    With measured offsets, a sensor's variance adds its upstream sensor's (its a_P carries
    that sensor's white noise). It starts where the online estimator stands after its first
    tick (public ``ekf.x``, ``ekf.P``); returns the states of ticks 1 .. ticks-1."""
    n, Ts = robot.n, robot.config.Ts
    geom = SensorGeometry.from_robot(robot)
    offsets = OffsetPropagator(robot, geom, settings.offset)
    accs = robot.config.accelerometers
    sensors = [np.nonzero(geom.joint == j)[0] for j in range(n)]  # each link's sensors
    var = np.array([a.noise**2 + a.resolution**2 / 12.0 for a in accs])  # per axis
    if settings.offset == "measured":  # a_P from the upstream sensor carries its noise too
        up = offsets.upstream_sensor[geom.joint]
        var = var + np.where(up >= 0, var[np.maximum(up, 0)], 0.0)
    R = [
        np.diag([robot.link_encoder_step[j] ** 2 / 12.0, *np.repeat(var[sj], 3)])
        for j, sj in enumerate(sensors)
    ]
    at = measurements_of(log)
    first = OnlineEstimator(robot, settings)
    first.step(at(0))
    filters = []
    for j in range(n):
        f = ExtendedKalmanFilter(dim_x=4, dim_z=1 + 3 * len(sensors[j]))
        f.F, f.Q = discretise(Ts, float(settings.jerk_psd[j]))
        f.x = first.ekf.x[j].reshape(4, 1).copy()
        f.P = first.ekf.P[j].copy()
        filters.append(f)
    out = np.zeros((ticks - 1, n, 4))
    for k in range(1, ticks):
        meas = at(k)
        assert np.isfinite(meas.q).all() and np.isfinite(meas.acc).all()  # all rows used
        for f in filters:
            f.predict()
        X = np.array([f.x.ravel() for f in filters])
        for j, f in enumerate(filters):
            offsets.update(X[:, 0], X[:, 1], X[:, 2], meas.acc)
            w_P, dw_P, a_P = offsets.w_P.copy(), offsets.dw_P.copy(), offsets.a_P.copy()
            prior = X.copy()

            def model(x, j=j, prior=prior, w_P=w_P, dw_P=dw_P, a_P=a_P):
                xs = prior.copy()
                xs[j] = x.ravel()
                h_acc, H_acc = predict_specific_force(geom, xs, w_P, dw_P, a_P)
                h = np.concatenate([[x.ravel()[0]], *(h_acc[s] for s in sensors[j])])
                H = np.vstack(
                    [[1.0, 0, 0, 0], *(np.pad(H_acc[s], ((0, 0), (0, 1))) for s in sensors[j])]
                )
                return h, H

            z = np.concatenate([[meas.q[j]], *(meas.acc[s] for s in sensors[j])])
            f.update(
                z.reshape(-1, 1),
                lambda x, model=model: model(x)[1],
                lambda x, model=model: model(x)[0].reshape(-1, 1),
                R=R[j],
            )
            X[j] = f.x.ravel()
        out[k - 1] = X
    return out


def test_bank_equals_filterpy_filtering_base_to_tip(arm_log):
    """With as many sweeps as the tree is deep, the batched bank reproduces sequential
    base-to-tip filtering by filterpy to numerical precision; the default 2 sweeps stays
    within a tiny fraction of the states' noise."""
    robot, log = arm_log
    ticks = 300
    ref = _filterpy_reference(
        robot, log, EstimatorSettings.from_config(robot, filter="joint", sweeps=3), ticks
    )
    at = measurements_of(log)
    for sweeps, tol in ((3, 1e-10), (2, None)):
        est = OnlineEstimator(
            robot, EstimatorSettings.from_config(robot, filter="joint", sweeps=sweeps)
        )
        got = np.array([est.step(at(k)) and est.ekf.x.copy() for k in range(ticks)])[1:]
        if tol is not None:
            np.testing.assert_allclose(got, ref, atol=tol, rtol=tol)
        else:
            err = np.abs(got[:, :, 2] - ref[:, :, 2]).max()  # accelerations
            assert err < 1e-3 * np.abs(ref[:, :, 2]).max() + 1e-6, err


def test_missing_saturated_and_bad_samples_are_left_out(arm_log):
    robot, log = arm_log
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="joint"))
    at = measurements_of(log)
    est.step(at(0))
    full = est.out.n_used.copy()
    assert np.all(full == 1 + 3 * np.bincount(est.geometry.joint, minlength=robot.n))
    meas = at(1)
    meas.acc[0] = np.nan  # no sample from sensor 0 this tick
    est.step(meas)
    j0 = est.geometry.joint[0]
    assert est.out.n_used[j0] == full[j0] - 3 and est.rejected.sum() == 0
    meas = at(2)
    meas.acc[0, 1] = np.inf
    meas.acc[1, 2] = robot.config.accelerometers[1].range  # saturated axis
    est.step(meas)
    assert est.rejected[j0] == 1 and est.saturated[est.geometry.joint[1]] == 1
    assert np.isfinite(est.ekf.x).all() and np.isfinite(est.ekf.P).all()
    meas = at(3)
    meas.q[:] = np.nan
    est.step(meas)
    assert np.isfinite(est.ekf.x).all()
    assert np.all(est.rejected >= 1)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.sampled_from(["ok", "nan", "inf", "sat", "huge"]), min_size=20, max_size=60))
def test_covariance_stays_symmetric_positive_definite(events):
    """Whatever mix of good, missing, non-finite, saturated and absurd samples arrives, the
    state stays finite and every P stays symmetric positive definite."""
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="joint"))
    rng = np.random.default_rng(len(events))
    from sea_multilink.measurement import Measurement

    meas = Measurement(0.0, np.zeros(1), np.zeros(1), np.zeros((1, 3)), np.full(1, np.nan))
    for k, ev in enumerate(events):
        meas.t = k * robot.config.Ts
        meas.q[:] = 0.1 + rng.normal(0, 1e-4)
        meas.theta[:] = meas.q + 0.01
        meas.acc[:] = pinocchio_specific_force(robot, meas.q, [0.0], [0.0]) + rng.normal(0, 0.02, 3)
        if ev == "nan":
            meas.acc[0, rng.integers(3)] = np.nan
        elif ev == "inf":
            meas.q[:] = np.inf
        elif ev == "sat":
            meas.acc[0, 0] = -robot.config.accelerometers[0].range
        elif ev == "huge":
            meas.acc[0] += 1e3
        est.step(meas)
        P = est.ekf.P[0]
        assert np.isfinite(est.ekf.x).all()
        np.testing.assert_allclose(P, P.T, atol=0)
        assert np.linalg.eigvalsh(P).min() > 0
