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
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.sensors.accel_model import predict_specific_force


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


def _filterpy_reference(robot, log, est: OnlineEstimator, ticks: int):
    """Joints filtered one by one, base to tip, each by filterpy's ExtendedKalmanFilter,
    each seeing its upstream joints' posteriors of this tick."""
    n = robot.n
    geom = est.geometry
    bank = est.ekf
    filters = []
    for j in range(n):
        f = ExtendedKalmanFilter(dim_x=4, dim_z=est.m)
        f.F, f.Q = bank.A[j].copy(), bank.Q[j].copy()
        filters.append(f)
    at = measurements_of(log)
    out = np.zeros((ticks, n, 4))
    for k in range(ticks):
        meas = at(k)
        if k == 0:
            est._initialise(meas)
            for j, f in enumerate(filters):
                f.x = est.ekf.x[j].reshape(4, 1).copy()
                f.P = est.ekf.P[j].copy()
        est._measurements(meas)  # the same z and mask as the bank
        for f in filters:
            f.predict()
        X = np.array([f.x.ravel() for f in filters])
        for j, f in enumerate(filters):
            est.offsets.update(X[:, 0], X[:, 1], X[:, 2], meas.acc)
            off = est.offsets
            prior = X.copy()
            prior[j] = f.x.ravel()
            used = est._used[j]
            sel = np.nonzero(used)[0]

            def model(x, j=j, prior=prior, off=off, sel=sel):
                xs = prior.copy()
                xs[j] = x.ravel()
                h_acc, H_acc = predict_specific_force(geom, xs, off.w_P, off.dw_P, off.a_P)
                h = np.zeros(est.m)
                H = np.zeros((est.m, 4))
                h[0], H[0, 0] = x.ravel()[0], 1.0
                for s in np.nonzero(geom.joint == j)[0]:
                    c = slice(est._col[s], est._col[s] + 3)
                    h[c], H[c, :3] = h_acc[s], H_acc[s]
                return h[sel], H[sel]

            f.update(
                est._z[j, sel].reshape(-1, 1),
                lambda x, model=model: model(x)[1],
                lambda x, model=model: model(x)[0].reshape(-1, 1),
                R=np.diag(est._R[j, sel]),
            )
            X[j] = f.x.ravel()
        out[k] = X
    return out


def test_bank_equals_filterpy_filtering_base_to_tip(arm_log):
    """With as many sweeps as the tree is deep, the batched bank reproduces sequential
    base-to-tip filtering by filterpy to numerical precision; the default 2 sweeps stays
    within a tiny fraction of the states' noise."""
    robot, log = arm_log
    ticks = 300
    ref = _filterpy_reference(
        robot,
        log,
        OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="joint", sweeps=3)),
        ticks,
    )
    at = measurements_of(log)
    for sweeps, tol in ((3, 1e-10), (2, None)):
        est = OnlineEstimator(
            robot, EstimatorSettings.from_config(robot, filter="joint", sweeps=sweeps)
        )
        got = np.array([est.step(at(k)) and est.ekf.x.copy() for k in range(ticks)])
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
