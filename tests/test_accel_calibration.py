"""Accelerometer calibration (section 3.3): mount and bias from 10 s of one joint moving,
on the rig and on each arm3 link; d_S unobservability; saturated / missing samples."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import read_only
from numpy.typing import NDArray

from sea_multilink.config import load_config
from sea_multilink.errors import IdentificationError
from sea_multilink.estimation.offsets import OffsetPropagator
from sea_multilink.experiments.identification_runs import uncalibrated
from sea_multilink.experiments.scenarios import calibration, calibration_arm, run_scenario
from sea_multilink.identification.accel_calibration import (
    SensorRecord,
    calibrate_accelerometer,
    despiked_encoders,
)
from sea_multilink.identification.pipeline import calibration_result
from sea_multilink.identification.states import wideband_states
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry, predict_specific_force


def _errors(true: SeaRobot, est, k: int) -> tuple[float, float, float]:
    """Observable position error [m] (the part off the joint axis), orientation error [deg],
    bias error [m/s²] (max abs over axes)."""
    gt = SensorGeometry.from_robot(true)
    u = gt.axis[k]
    dp = est.p0 - gt.p0[k]
    dp_obs = dp - u * (u @ dp)
    c = (np.trace(est.R0.T @ gt.R0[k]) - 1) / 2
    ang = math.degrees(math.acos(min(1.0, max(-1.0, c))))
    return float(np.linalg.norm(dp_obs)), ang, float(np.max(np.abs(est.bias - gt.bias[k])))


def _edge_ticks(Ts: float) -> int:
    """Ticks left out at each end of a log: the settling time of the calibration's zero-phase
    filter, a 4th-order Butterworth at 10 Hz, whose slowest poles decay at
    σ = 2π·10·sin(π/8) 1/s, to a residue of 1e-5: ln(1e5) / σ ≈ 0.479 s."""
    sigma = 2 * math.pi * 10.0 * math.sin(math.pi / 8)
    return math.ceil(math.log(1e5) / sigma / Ts)


def _run(robot: SeaRobot, joint: str, seed: int) -> SeaLog:
    sc = calibration(robot, joint=joint, seconds_per_joint=10.0)
    return run_scenario(robot, sc, seed=seed).log


@pytest.fixture(scope="module")
def rig_log() -> SeaLog:
    """The rig's calibration run (10 s of the joint moving), read-only: one log for the tests
    whose claims (d_S unobservable, bad samples counted, the CLI's files) hold on any."""
    return read_only(_run(SeaRobot.from_yaml("paper_rig", calibrated=False), "joint", seed=4))  # type: ignore[no-any-return]


def test_model_matches_accel_model() -> None:
    """The vectorised calibration model equals predict_specific_force (the estimator's h)
    up to the sensor's 250 Hz low-pass, which the calibration model adds."""
    from sea_multilink.estimation.differentiation import offline_smooth

    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    geom = SensorGeometry.from_robot(robot)
    N = 400
    t = np.arange(N) * robot.config.Ts
    q = 0.4 * np.sin(np.outer(t, [1.0, 2.0, 3.0]) * 2)
    log = SeaLog(t, robot.joint_names, robot.sensor_names, q, q, q * 0, np.zeros((N, 3, 3)))
    qs, dqs, ddqs = offline_smooth(q, robot.config.Ts)
    prop = OffsetPropagator(robot, geom, "model")
    for k in range(3):
        model = SensorRecord(robot, log, k, 0.05, geom, cutoff=None)
        pred = model.predict(geom.p0[k], geom.R0[k], geom.bias[k])
        for i in (100, 200, 300):
            x = np.column_stack([qs[i], dqs[i], ddqs[i]])
            prop.update_from_states(x, None)
            h, _ = predict_specific_force(geom, x, prop.w_P, prop.dw_P, prop.a_P, jacobian=False)
            u = int(np.searchsorted(model.t, t[i]))  # the edges are left out
            assert model.t[u] == t[i]
            np.testing.assert_allclose(pred[u], h[k], atol=1e-2)  # LPF lag: ~3e-3


@pytest.mark.parametrize(
    ("name", "sensor"),
    [("paper_rig", "acc"), ("arm3", "acc_link1"), ("arm3", "acc_link2"), ("arm3", "acc_link3")],
)
def test_mount_and_bias_within_tolerance(name: str, sensor: str) -> None:
    true = SeaRobot.from_yaml(name, calibrated=False)
    nominal = SeaRobot(uncalibrated(load_config(name)))
    k = true.sensor_names.index(sensor)
    log = _run(true, true.joint_names[true.sensor_joint_index[k]], seed=5 + k)
    est = calibrate_accelerometer(nominal, log, sensor)
    dp, ang, db = _errors(true, est, k)
    # a clean run: all but the edges are used, and at most 1 % more (5σ outliers) left out
    used_max = log.n_ticks - 2 * _edge_ticks(log.Ts)
    assert used_max - 0.01 * log.n_ticks <= est.n_used <= used_max
    if sensor == "acc_link1":
        # vertical yaw axis, fixed in space: the heading about the axis (theta_S) and the
        # position along it (d_S) are structurally unobservable from yaw alone (reported, no
        # number); the tilt-bias mix is only weakly determined: estimated, with a
        # standard error and a warning
        obs = dict(zip(est.names, est.observable, strict=True))
        assert not obs["theta_S"] and np.isnan(est.std_error[0]) and not obs["d_S"]
        assert any("theta_S" in u for u in est.unobservable)
        assert all(obs[n] for n in est.names if n not in ("theta_S", "d_S"))
        assert any("b_y" in w for w in est.warnings)
        cfg = load_config(name).accelerometers[k]
        m = cfg.mount
        truth = {"r_S": m.r_S, "alpha_S": m.alpha_S, "b_x": cfg.bias[0]}  # type: ignore[union-attr]
        err = {n: abs(est.value[est.names.index(n)] - v) for n, v in truth.items()}
        assert err["r_S"] < 0.002, err
        assert np.degrees(err["alpha_S"]) < 0.5, err
        assert err["b_x"] < 0.005, err
        for n in ("b_y", "b_z"):  # within 4 standard errors of the truth
            i = est.names.index(n)
            assert abs(est.value[i] - cfg.bias[i - 4]) < 4 * est.std_error[i] + 1e-3, n
        return
    assert dp < 0.002, dp
    assert ang < 0.5, ang
    assert db < 0.005, db


def test_d_S_unobservable_on_the_rig(rig_log: SeaLog) -> None:
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    log = rig_log
    est = calibrate_accelerometer(robot, log, "acc", mode="dh")
    i = est.names.index("d_S")
    assert not est.observable[i] and np.isnan(est.std_error[i])
    assert est.value[i] == pytest.approx(0.02)  # the prior (config) value is kept
    assert any("d_S" in u for u in est.unobservable)
    assert "upstream joint" in est.hint
    # the other six are determined
    assert all(est.observable[j] for j in range(7) if j != i)
    res = calibration_result(robot, est, source="run.csv")
    assert not res.params["d_S"].observable


def test_saturated_and_missing_samples_left_out_and_counted(rig_log: SeaLog) -> None:
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    log = rig_log
    acc = log.acc.copy()
    acc[100:150, 0, :] = np.nan  # dropout
    acc[3000:3010, 0, 1] = robot.config.accelerometers[0].range  # clipped at +range
    bad = replace(log, acc=acc)
    est = calibrate_accelerometer(robot, bad, "acc")
    assert est.n_missing == 50
    assert est.n_saturated >= 10
    near = int(est.extra["n_near_saturation"])  # type: ignore[call-overload]
    assert near > 0
    left = est.extra["left_out"]
    assert left["near_saturation"] == near  # type: ignore[index]
    assert left["near_gap"] > 0  # type: ignore[index]
    assert est.n_used + sum(left.values()) == log.n_ticks  # type: ignore[attr-defined]
    good = calibrate_accelerometer(robot, log, "acc")
    assert np.max(np.abs(est.p0 - good.p0)) < 5e-4


def test_calibration_file_applies_to_config(tmp_path) -> None:
    true = SeaRobot.from_yaml("arm3", calibrated=False)
    nominal = SeaRobot(uncalibrated(load_config("arm3")))
    log = _run(true, "shoulder", seed=3)
    est = calibrate_accelerometer(nominal, log, "acc_link2")
    d = tmp_path / "cal"
    calibration_result(nominal, est, source="x.csv").write(d / "acc_link2.yaml")
    cfg = nominal.config.model_copy(update={"calibration": str(d)})
    robot = SeaRobot.calibrated(cfg)
    k = robot.sensor_names.index("acc_link2")
    geom = SensorGeometry.from_robot(robot)
    np.testing.assert_allclose(geom.p0[k], est.p0, atol=1e-9)
    np.testing.assert_allclose(geom.bias[k], est.bias, atol=1e-12)


def test_cli_calibrate(tmp_path, capsys, rig_log: SeaLog) -> None:
    import argparse

    from sea_multilink.cli.identification import register
    from sea_multilink.log import write_log
    from sea_multilink.robot.calibration import read_result

    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    log = tmp_path / "cal.csv"
    run = rig_log
    write_log(log, run)
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command", required=True))
    out = tmp_path / "calibration" / "paper_rig" / "acc.yaml"
    args = parser.parse_args(
        ["calibrate", "paper_rig", str(log), "--sensor", "acc", "--out", str(out)]
    )
    assert args.func(args) == 0
    data = read_result(out)
    assert data["kind"] == "sea_multilink.accelerometer"
    assert data["parameters"]["d_S"]["observable"] is False
    edge = 2 * _edge_ticks(robot.config.Ts)  # both ends
    assert data["samples"]["used"] == run.n_ticks - edge
    assert data["samples"]["edge"] == edge and data["samples"]["missing"] == 0
    assert "d_S: unobservable" in capsys.readouterr().out
    assert (out.parent / "acc_residuals.png").stat().st_size > 10_000  # residual figure


def test_axis_position_observable_when_the_upstream_joint_moves() -> None:
    """The hint's claim: with base_yaw swinging too, the shoulder axis rotates and
    acc_link2's position along it (unobservable from the shoulder alone) is determined."""
    from sea_multilink.motion.scenario import Scenario, home_pose
    from sea_multilink.motion.trajectory import MinJerkPath

    true = SeaRobot.from_yaml("arm3", calibrated=False)
    nominal = SeaRobot(uncalibrated(load_config("arm3")))
    q0 = home_pose(true)
    rng = np.random.default_rng(0)
    pts = [q0]
    for _ in range(8):
        q = q0.copy()
        q[0], q[1] = rng.uniform(-1, 1), q0[1] + rng.uniform(-0.8, 0.8)
        pts.append(q)
    pts.append(q0)
    times = np.arange(len(pts)) * 1.1
    sc = Scenario("yaw+shoulder", MinJerkPath(times, np.array(pts)), q0, times[-1] + 0.5, False)
    log = run_scenario(true, sc, seed=3).log
    est = calibrate_accelerometer(nominal, log, "acc_link2")
    assert est.unobservable == ()
    gt = SensorGeometry.from_robot(true)
    k = true.sensor_names.index("acc_link2")
    assert np.max(np.abs(est.p0 - gt.p0[k])) < 0.001  # all three components, incl. along u


def test_the_sensors_filter_order_is_modelled() -> None:
    """A sensor with a 20 Hz second-order Butterworth (filter_order: 2), simulated so and
    calibrated with the same order, is calibrated as well as the first-order pair of the same
    bandwidth; calibrating it as first-order (the wrong filter) is measurably worse: the
    residual leaves the spec (the guard's ratio above 3) and the mount moves by millimetres."""

    def cfg_with(order: int):
        cfg = load_config("paper_rig")
        accs = [
            a.model_copy(update={"bandwidth": 20.0, "filter_order": order})
            for a in cfg.accelerometers
        ]
        return cfg.model_copy(update={"accelerometers": accs})

    res = {}
    for sim_order, cal_order in [(1, 1), (2, 2), (2, 1)]:
        true = SeaRobot(cfg_with(sim_order))
        log = _run(true, "joint", seed=5)
        est = calibrate_accelerometer(SeaRobot(uncalibrated(cfg_with(cal_order))), log, "acc")
        res[sim_order, cal_order] = (*_errors(true, est, 0), float(np.max(est.spec_ratio)))
        dp, ang, db, ratio = res[sim_order, cal_order]
        print(
            f"simulated with order {sim_order}, calibrated with {cal_order}: position "
            f"{dp * 1e3:.2f} mm, angle {ang:.4f} deg, bias {db:.4f} m/s2, residual "
            f"{ratio:.2f} x spec"
        )
    (dp1, ang1, db1, r1), (dp2, ang2, db2, r2) = res[1, 1], res[2, 2]
    assert dp1 < 0.5e-3 and ang1 < 0.05 and db1 < 0.002 and r1 < 1.5, res[1, 1]
    # as good as the first-order pair (to 20 % or the targets' tenth)
    assert dp2 < 1.2 * dp1 + 0.05e-3, res
    assert ang2 < 1.2 * ang1 + 0.005, res
    assert db2 < 1.2 * db1 + 0.0002, res
    assert r2 < 1.2 * r1, res
    dpw, _, _, rw = res[2, 1]
    assert rw > 3.0 and rw > 3 * r2, res  # the residual says the model is wrong
    assert dpw > 5 * dp2 and dpw > 0.5e-3, res  # and the mount is off the target


def _true_mount_ratio(robot: SeaRobot, log: SeaLog, sensor: str) -> NDArray[np.float64]:
    """Residual RMS per axis at the simulator's true mount and bias (no fit) over what the
    spec explains (``SensorRecord.spec``)."""
    geom = SensorGeometry.from_robot(robot)
    k = robot.sensor_names.index(sensor)
    rec = SensorRecord(robot, log, k, 0.05, geom, 10.0)
    r = rec.predict(geom.p0[k], geom.R0[k], geom.bias[k]) - rec.y
    return np.sqrt(np.mean(r**2, axis=0)) / rec.spec  # type: ignore[no-any-return]


@pytest.mark.parametrize("noiseless", [False, True])
def test_fast_whole_arm_residual_at_the_true_mount_is_what_the_spec_explains(noiseless) -> None:
    """The UR5's designed whole-arm run (2.6 rad/s, up to 18 rad/s²), cut mid-move: at the true
    mount the wrist sensors' residual is what the spec explains, 0.8-1.2 x with the
    configured noise and at most 1.1 x with a noiseless, unquantised accelerometer (the spec
    is then the encoders' quantisation alone, as white noise through their lever arms' norms:
    a bound in the mean, which the collision-clear designed path of 2026-12-17 reaches, acc6
    y at 1.0008 x). Before
    the simulator's sensors read the trajectory's velocity (they read the integrator's state
    velocity, dt/2 q̈ behind it) acc6 was at 1.31 x and, noiseless, 3.75 x (docs/
    identification.md, "Residual at the true mount")."""
    cfg = load_config("ur5")
    if noiseless:
        accs = [a.model_copy(update={"noise": 0.0, "resolution": 0.0}) for a in cfg.accelerometers]
        cfg = cfg.model_copy(update={"accelerometers": accs})
    robot = SeaRobot(cfg)
    sc = calibration_arm(robot, design="information", duration=10.0)
    log = run_scenario(robot, sc, seed=7).log
    cut = log.window(1.9, log.t[-1] - 1.3)
    assert np.abs(cut.truth.dq).max() > 2.0  # type: ignore[union-attr]  # a fast run
    for sensor in ("acc4", "acc6"):
        ratio = _true_mount_ratio(robot, cut, sensor)
        lo, hi = (0.0, 1.1) if noiseless else (0.8, 1.2)
        assert np.all((lo <= ratio) & (ratio <= hi)), (sensor, ratio)


def test_sensor_record_on_given_states(rig_log: SeaLog) -> None:
    """``states``: the model on the given (q, q̇, q̈) in place of the encoders'; the encoders'
    own five-point states give the default record exactly; without a cutoff it is an error."""
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    geom = SensorGeometry.from_robot(robot)
    default = SensorRecord(robot, rig_log, 0, 0.05, geom, 10.0)
    q_log, _ = despiked_encoders(robot, rig_log)
    given = SensorRecord(
        robot, rig_log, 0, 0.05, geom, 10.0, states=wideband_states(q_log, rig_log.t, rig_log.Ts)
    )
    np.testing.assert_array_equal(default.A, given.A)
    np.testing.assert_array_equal(default.L, given.L)
    with pytest.raises(IdentificationError, match="only with a cutoff"):
        SensorRecord(robot, rig_log, 0, 0.05, geom, None, states=(q_log, q_log, q_log))
