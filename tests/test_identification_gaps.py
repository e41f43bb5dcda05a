"""Empty encoder and torque cells in identification and calibration (issue 11): each is a gap
(the signal's stretches split there, the samples within the filter's settling time of it left
out and counted), and what is left gives the clean log's results within a tight tolerance.

A 12 s optimised excitation (the rig, arm3) and a 10 s calibration swing, with the link
encoders empty for 1 tick at t = 4 s and for 50 ticks from t = 8 s (excitation; 3 s and 6 s in
the calibration swing), mid-swing. Tolerances: each identified parameter within 1.5 of its
standard errors or 0.05 % of its value of the clean log's, a link-side one also within 1.5 x
K's relative standard error of its value (the link side scales with K, which its standard
errors take as known: on the rig K's is 0.09 %), and the link torques the two fits predict
within 0.05 % of the torque RMS (or 1.5 x K's relative standard error); each calibrated
parameter within 2 standard errors of the clean log's, and both mounts within the issue's
0.5 mm, 0.05° and 0.002 m/s² of the truth. About 17 % of the samples go, so the results must
also differ."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sea_multilink.config import load_config, with_gyros
from sea_multilink.errors import IdentificationError
from sea_multilink.experiments.identification_runs import run_excitation
from sea_multilink.experiments.scenarios import calibration, run_scenario
from sea_multilink.identification import edges
from sea_multilink.identification import link_dynamics as ld
from sea_multilink.identification.accel_calibration import calibrate_accelerometer, calibrate_gyro
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.identification.pipeline import identify_dynamics
from sea_multilink.identification.results import DynamicsResult, ParameterValue
from sea_multilink.identification.states import id_states
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry

K_SETTLE = math.ceil(edges.settling_time(10.0, 4) / 0.002)  # 240 ticks: 0.48 s at 2 ms


def emptied(log: SeaLog, group: str, spans: list[tuple[int, int]], joint: int | None = None):
    """``log`` with the cells of ``group`` (q, theta, tau_m) empty over the tick ``spans``, of
    every joint or of ``joint`` only."""
    x = getattr(log, group).copy()
    for a, b in spans:
        x[a:b, slice(None) if joint is None else joint] = np.nan
    return dataclasses.replace(log, **{group: x})


@pytest.fixture(scope="module", params=["paper_rig", "arm3"])
def case(request: pytest.FixtureRequest) -> tuple[SeaRobot, SeaLog, DynamicsResult]:
    robot = SeaRobot.from_yaml(request.param, calibrated=False)
    exc = optimize_excitation(robot, maxiter=2, seed=0)
    log = run_excitation(robot, exc.scenario(), seed=1).log
    return robot, log, identify_dynamics(robot, log)


MOTOR = ("K", "J_m", "f_v", "f_c")


def k_rel_se(res: DynamicsResult) -> float:
    """The largest relative standard error of a K: the link side's values scale with K
    (τ_sp = K(θ - q) = Y π is homogeneous), so they move with it, beyond their own standard
    errors (which take K as known)."""
    return max(j.params["K"].std_error / abs(j.params["K"].value) for j in res.joints)


def tolerance(res: DynamicsResult, p: str, v: ParameterValue) -> float:
    """1.5 standard errors, or 0.05 % of the value; a link-side value also 1.5 x K's
    relative standard error of it (:func:`k_rel_se`)."""
    scale = 5e-4 if p in MOTOR else max(5e-4, 1.5 * k_rel_se(res))
    return max(1.5 * v.std_error, scale * abs(v.value))


def assert_close_not_equal(clean: DynamicsResult, damaged: DynamicsResult, joints: list[str]):
    """Every parameter within :func:`tolerance` of the clean one; those of ``joints`` not all
    identical to the clean ones, the other joints' motor-side parameters identical."""
    for jc, jd in zip(clean.joints, damaged.joints, strict=True):
        diffs = []
        for p, v in jc.params.items():
            d = abs(jd.params[p].value - v.value)
            assert d <= tolerance(clean, p, v), (jc.name, p, d, v)
            diffs.append(d)
        if jc.name in joints:
            assert max(diffs) > 0.0, jc.name
        else:
            for p in ("K", "J_m", "f_v", "f_c"):
                assert jd.params[p].value == jc.params[p].value, (jc.name, p)


def link_torque_difference(robot: SeaRobot, log: SeaLog, a: DynamicsResult, b: DynamicsResult):
    """RMS of the difference of the link torques two fits predict on the log's states, as a
    share of the torque RMS, per joint."""
    S = id_states(log)
    ta = ld.predict_link_torque(robot, np.asarray(a.link_parameters), S.q, S.dq, S.ddq)
    tb = ld.predict_link_torque(robot, np.asarray(b.link_parameters), S.q, S.dq, S.ddq)
    return np.sqrt(np.mean((ta - tb) ** 2, axis=0) / np.mean(ta**2, axis=0))


def test_link_encoder_dropouts_mid_swing_are_gaps(case) -> None:
    """q empty on every joint for 1 tick at 4 s and 50 ticks from 8 s: 51 empty ticks, 960
    ticks within the settling time of them (4 x 240) left out and counted apart from the 480
    of the log's ends; the results are the clean log's within the tolerance, not identical."""
    robot, log, clean = case
    assert np.all(np.abs(log.truth.dq[[2000, 4000]]) > 0.1)  # type: ignore[union-attr]  # mid-swing
    damaged = identify_dynamics(robot, emptied(log, "q", [(2000, 2001), (4000, 4050)]))
    sm = damaged.samples
    assert (sm["training_empty"], sm["training_near_empty"]) == (51, 4 * K_SETTLE)
    assert sm["training_edge"] == 2 * K_SETTLE
    assert sm["training_missing"] == 0
    assert all(v == 0 for v in sm["training_left_out_joint"].values())
    assert damaged.left_out == clean.left_out == []
    for jc, jd in zip(clean.joints, damaged.joints, strict=True):
        for p, v in jc.params.items():
            d = abs(jd.params[p].value - v.value)
            assert d <= tolerance(clean, p, v), (jc.name, p, d, v)
            assert d > 0.0, (jc.name, p)  # the samples really went
    rel = link_torque_difference(robot, log, clean, damaged)
    assert np.all(rel < max(5e-4, 1.5 * k_rel_se(clean))), rel
    assert np.all(rel > 0.0)


def test_a_motor_encoder_and_a_torque_dropout_cut_their_joint_only(case) -> None:
    """θ of the shoulder empty for 50 ticks, τ_m of the elbow for 20 (the rig: both on its
    joint): no row of the log is cut (the other joints keep those ticks); the shoulder leaves
    50 + 2 x 240 ticks out of its motor side and its link row, the elbow 21 + 2 x 240 (its τ_m
    is centred on the ticks, so 20 empty cells leave 21 centred values unknown); arm3's base's
    motor side is the clean log's bit for bit, the rest within the tolerance."""
    robot, log, clean = case
    j_theta, j_tau = min(1, robot.n - 1), robot.n - 1
    damaged_log = emptied(
        emptied(log, "theta", [(3000, 3050)], j_theta), "tau_m", [(4500, 4520)], j_tau
    )
    damaged = identify_dynamics(robot, damaged_log)
    sm = damaged.samples
    assert (sm["training_empty"], sm["training_near_empty"]) == (0, 0)
    expected = np.zeros(robot.n, int)
    expected[j_theta] += 50 + 2 * K_SETTLE
    expected[j_tau] += 21 + 2 * K_SETTLE
    assert list(sm["training_left_out_joint"].values()) == expected.tolist()
    assert_close_not_equal(clean, damaged, [robot.joint_names[j] for j in (j_theta, j_tau)])
    rel = link_torque_difference(robot, log, clean, damaged)
    assert np.all(rel < max(5e-4, 1.5 * k_rel_se(clean))), rel
    assert np.any(rel > 0.0)


@pytest.mark.parametrize(
    ("name", "joint", "sensor"), [("paper_rig", "joint", "acc"), ("arm3", "shoulder", "acc_link2")]
)
def test_calibration_leaves_an_encoder_dropout_out(name: str, joint: str, sensor: str) -> None:
    """10 s of one joint swinging, q of every joint empty for 1 tick at 3 s and 50 ticks from
    6 s: 51 empty and 960 near-empty ticks left out; the mount within 2 standard errors of the
    clean log's, not identical, both within 0.5 mm (off the axis), 0.05° and 0.002 m/s² of
    the truth. An empty cell of a joint further out (arm3's elbow) does not touch the
    shoulder link's sensor: nothing left out, the clean result."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    log = run_scenario(robot, calibration(robot, joint=joint, seconds_per_joint=10.0), seed=4).log
    clean = calibrate_accelerometer(robot, log, sensor)
    est = calibrate_accelerometer(robot, emptied(log, "q", [(1500, 1501), (3000, 3050)]), sensor)
    left = est.extra["left_out"]
    assert (left["empty"], left["near_empty"], left["edge"]) == (51, 4 * K_SETTLE, 2 * K_SETTLE)  # type: ignore[index]
    assert est.n_used == clean.n_used - 51 - 4 * K_SETTLE
    obs = est.observable
    d = np.abs(est.value - clean.value)[obs]
    assert np.all(d <= 2.0 * clean.std_error[obs]), (d, clean.std_error[obs])
    assert np.all(d > 0.0)
    gt = SensorGeometry.from_robot(robot)
    k = robot.sensor_names.index(sensor)
    for e in (clean, est):
        u = gt.axis[k]
        dp = e.p0 - gt.p0[k]
        c = (np.trace(e.R0.T @ gt.R0[k]) - 1) / 2
        assert np.linalg.norm(dp - u * (u @ dp)) < 5e-4
        assert math.degrees(math.acos(min(1.0, c))) < 0.05
        assert np.max(np.abs(e.bias - gt.bias[k])) < 0.002
    if robot.n > 1:
        outer = calibrate_accelerometer(robot, emptied(log, "q", [(3000, 3050)], 2), sensor)
        assert outer.extra["left_out"]["empty"] == 0  # type: ignore[index]
        np.testing.assert_array_equal(outer.value, clean.value)


def test_gyro_calibration_leaves_an_encoder_dropout_out() -> None:
    """arm3's shoulder swinging with gyros of known bias, q of every joint empty for 50 ticks
    at 3 s: those ticks and 2 x 240 around them left out and counted; the bias within 4
    standard errors (plus 1 mrad/s) of the truth, as on the clean log, and not identical."""
    bias = np.array([[0.01, -0.02, 0.005], [0.012, 0.015, -0.01], [-0.01, 0.0, 0.02]])
    spec = {"noise": 0.09, "range": 35.0}
    true = SeaRobot(with_gyros(load_config("arm3"), spec, bias=bias))
    log = run_scenario(true, calibration(true, joint="shoulder", seconds_per_joint=6.0), seed=3).log
    nominal = SeaRobot(with_gyros(load_config("arm3"), spec))
    clean = calibrate_gyro(nominal, log, "acc_link2")
    est = calibrate_gyro(nominal, emptied(log, "q", [(1500, 1550)]), "acc_link2")
    assert (est.left_out["empty"], est.left_out["near_empty"]) == (50, 2 * K_SETTLE)
    assert est.n_used == clean.n_used - 50 - 2 * K_SETTLE
    for e in (clean, est):
        assert np.all(np.abs(e.bias - bias[1]) < 4 * e.std_error + 1e-3), (e.bias, e.std_error)
    assert np.all(est.bias != clean.bias)


def test_the_link_regressor_filtered_after_the_model_is_the_filtered_torque(case) -> None:
    """On a simulated log's true angles and the true parameters x, Pinocchio's regressor
    [Y, diag(q̇)] evaluated on the wideband states and filtered column by column
    (``id_states(link_regressor=)``) gives Y_link x = the filtered spring torque within 2e-4
    of its RMS on every joint (the filter commutes with a model linear in its parameters), at
    most half as far as the same regressor on the filtered states (filter(Y(x)) !=
    Y(filter(x))). Measured: the rig 3.6e-7 against 3.4e-5; arm3 1.4e-4, 7.3e-6, 3.6e-5
    against 8.0e-4, 4.6e-5, 1.0e-4 (what is left on arm3 is not the filter's order; not
    traced here)."""
    robot, log, _ = case
    n = robot.n
    T = log.truth
    assert T is not None
    exact = dataclasses.replace(log, q=T.q, theta=T.theta)

    def pinocchio_regressor(q, dq, ddq):
        return ld.stacked_regressor(robot, q, dq, ddq).reshape(len(q), n, 11 * n)

    S = id_states(exact, link_regressor=pinocchio_regressor)
    assert S.Y_link is not None
    x = ld.nominal_parameters(robot)
    tau = S.tau_sp(robot.K)
    rms = np.sqrt(np.mean(tau**2, axis=0))
    after = np.sqrt(np.mean((S.Y_link @ x - tau) ** 2, axis=0)) / rms
    on_filtered = ld.predict_link_torque(robot, x, S.q, S.dq, S.ddq)
    before = np.sqrt(np.mean((on_filtered - tau) ** 2, axis=0)) / rms
    assert np.all(after < 2e-4), after
    assert np.all(after < 0.5 * before), (after, before)


def test_a_motor_encoder_without_any_sample_leaves_its_joint_out_with_the_reason(case) -> None:
    """θ of the last joint empty over the whole log: that joint's motor side and K are left
    out naming the empty cells (not "record a longer run"), its validation is NaN, the other
    joints are identified; on the rig, its only joint, the run stops with that reason."""
    robot, log, clean = case
    dead = emptied(log, "theta", [(0, log.n_ticks)], robot.n - 1)
    why = "none of the 5520 usable ticks has its θ and τ_m: every one is an empty theta"
    if robot.n == 1:
        with pytest.raises(IdentificationError, match=why):
            identify_dynamics(robot, dead)
        return
    res = identify_dynamics(robot, dead, validate=dead)
    last = robot.joint_names[-1]
    assert [t.split(":")[0] for t in res.left_out if why in t] == [
        f"{last}.J_m, {last}.f_v, {last}.f_c",
        f"{last}.K",
    ]
    assert math.isnan(res.validation[last]["motor"]["rms_error"])
    for jc, jd in zip(clean.joints[:-1], res.joints[:-1], strict=True):
        assert jd.params["J_m"].value == jc.params["J_m"].value  # the others untouched
