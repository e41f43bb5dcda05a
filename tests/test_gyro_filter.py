"""Gyroscopes in the arm filter (#12.5): logs without gyro columns estimate bit-identically,
the rig's arm filter still equals the bank, the gyro rows are the gyro model's, masked as
the accelerometers', and a gyro lowers the q̇ error where the encoder is coarse."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sea_multilink import SeaRobot
from sea_multilink.config import load_config, with_gyros
from sea_multilink.estimation.estimator import (
    EstimatorSettings,
    OnlineEstimator,
    estimate_log,
    measurements_of,
)
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.sensors.gyro_model import GyroGeometry, TreeGyroModel

GYRO = {"noise": 0.09, "range": 35.0}  # 0.005 rad/s/√Hz through a 250 Hz first-order filter
FIELDS = ("q", "dq", "ddq", "tau_de", "tau_mob", "tau_rtob", "nis")


@pytest.fixture(scope="module")
def arm3_gyro():
    """arm3 with a gyro on every IMU (biases 1 cm/s-class), 0.8 s of free excitation."""
    cfg = load_config("arm3")
    bias = np.random.default_rng(3).normal(0, 0.01, (3, 3))
    robot = SeaRobot(with_gyros(cfg, GYRO, bias=bias))
    return robot, SeaRobot(cfg), run_scenario(robot, excitation(robot, duration=0.8), seed=2).log


def test_logs_without_gyro_columns_estimate_bit_identically(arm3_gyro):
    """A robot whose config has gyros, on a log without gyro columns, gives exactly the
    estimates of the robot without gyros (every output, both filters, and the smoother)."""
    robot, plain, log = arm3_gyro
    nog = dataclasses.replace(log, gyro=None)
    for kind, smooth in (("arm", False), ("arm", True), ("joint", False)):
        a = estimate_log(
            robot, nog, EstimatorSettings.from_config(robot, filter=kind), smooth=smooth
        )
        b = estimate_log(
            plain, nog, EstimatorSettings.from_config(plain, filter=kind), smooth=smooth
        )
        for f in FIELDS:
            np.testing.assert_array_equal(a[f], b[f], err_msg=f"{kind} {smooth} {f}")


def test_the_bank_ignores_the_gyros(arm3_gyro):
    """The per-joint bank reads the accelerometers only: gyro columns change nothing."""
    robot, _, log = arm3_gyro
    s = EstimatorSettings.from_config(robot, filter="joint")
    a, b = estimate_log(robot, log, s), estimate_log(robot, dataclasses.replace(log, gyro=None), s)
    for f in FIELDS:
        np.testing.assert_array_equal(a[f], b[f])


def test_rig_arm_filter_still_equals_the_bank_without_gyro_samples():
    """On the rig with a gyro configured but no gyro in the log, the arm filter with fixed
    jerk densities equals the paper's per-joint filter to rounding, as without gyros
    (tests/test_arm_filter.py)."""
    robot = SeaRobot(with_gyros(load_config("paper_rig"), GYRO))
    log = dataclasses.replace(
        run_scenario(robot, excitation(robot, duration=1.0), seed=1).log, gyro=None
    )
    bank = estimate_log(robot, log, EstimatorSettings.from_config(robot, filter="joint"))
    fixed = EstimatorSettings.from_config(robot, filter="arm", jerk_psd_window=0.0)
    arm = estimate_log(robot, log, fixed)
    for name in ("q", "dq", "ddq", "tau_de", "nis"):
        scale = max(1.0, float(np.abs(bank[name]).max()))
        np.testing.assert_allclose(arm[name], bank[name], rtol=0, atol=1e-10 * scale)


def test_gyro_rows_are_the_gyro_model_and_masked(arm3_gyro):
    """The arm filter's gyro rows hold the gyro model's h and H at the prior (q̈ and jerk
    columns 0); a NaN gyro is no sample, an infinite axis is rejected and counted, an axis at
    its range is saturated and counted; the NIS per gyro has 3 degrees of freedom."""
    robot, _, log = arm3_gyro
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm"))
    arm = est.arm
    assert arm is not None and arm.gyro is not None
    model = TreeGyroModel(robot, GyroGeometry.from_robot(robot))
    at = measurements_of(log)
    nis = []
    for k in range(300):
        meas = at(k)
        rej, sat = est.rejected.copy(), est.saturated.copy()
        if k == 100:
            meas.gyro[0] = np.nan  # no sample
        if k == 101:
            meas.gyro[1, 0] = np.inf
        if k == 102:
            meas.gyro[2, 1] = 40.0  # beyond the 35 rad/s range
        x_prior = arm.A @ arm.x.ravel()  # the prior the step linearises at
        est.step(meas)
        used = est._used
        rows, cols = est._gyro_row, est._gyro_col
        for s in range(3):
            u = used[rows[s], cols[s] : cols[s] + 3]
            expect = np.isfinite(meas.gyro[s]) & (np.abs(meas.gyro[s]) < 34.0)
            np.testing.assert_array_equal(u, expect)
        if k == 101:
            assert est.rejected[rows[1]] == rej[rows[1]] + 1
        if k == 102:
            assert est.saturated[rows[2]] == sat[rows[2]] + 1
        if k == 150:
            h, H = model.evaluate(x_prior.reshape(robot.n, 4))
            for s in range(3):
                np.testing.assert_allclose(arm._h[rows[s], cols[s] : cols[s] + 3], h[s], atol=1e-12)
                Hl = arm._H[rows[s], cols[s] : cols[s] + 3].reshape(3, robot.n, 4)
                np.testing.assert_allclose(Hl[:, :, :3], H[s].transpose(0, 2, 1), atol=1e-12)
                assert np.all(Hl[:, :, 2:] == 0.0)
        if k >= 150:
            nis.append(arm.nis_gyro.copy())
    assert 1.5 < float(np.mean(nis)) < 4.5  # χ²(3): mean 3


def test_a_gyro_lowers_the_velocity_error_where_the_encoder_is_coarse():
    """The rig with a 10-bit link encoder (6.1 mrad steps: differentiated, 1.2 rad/s of
    noise per sample) and a gyro of 0.002 rad/s per sample: the gyro measures q̇ directly,
    600 times more precisely per sample than the encoder's difference, so the filter's q̇
    error must drop by at least a quarter (measured: 1.0 → 0.6 mrad/s, fixed seed); the
    same rig with the bundled 16-bit encoder and a MEMS-class gyro (0.09 rad/s) changes it
    by less than 10 % (docs/estimation.md, "Gyroscopes": the encoder and the accelerometer
    already give q̇ to 0.5 mrad/s)."""
    base = load_config("paper_rig")
    coarse = base.model_copy(
        update={"joints": [j.model_copy(update={"link_encoder_bits": 10}) for j in base.joints]}
    )
    errors = {}
    for label, cfg, spec in (
        ("coarse", coarse, {"noise": 0.002, "range": 35.0}),
        ("bundled", base, GYRO),
    ):
        robot = SeaRobot(with_gyros(cfg, spec))
        log = run_scenario(robot, excitation(robot, duration=2.0), seed=1).log
        skip = round(0.4 / robot.config.Ts)
        s = EstimatorSettings.from_config(robot, filter="arm")
        for with_gyro in (False, True):
            lg = log if with_gyro else dataclasses.replace(log, gyro=None)
            dq = estimate_log(robot, lg, s)["dq"]
            errors[label, with_gyro] = float(np.sqrt(np.mean((dq - log.truth.dq)[skip:] ** 2)))
    assert errors["coarse", True] < 0.75 * errors["coarse", False], errors
    assert abs(errors["bundled", True] / errors["bundled", False] - 1.0) < 0.1, errors
