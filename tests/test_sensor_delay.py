"""The arm filter's sensor delay (``estimation.sensor_delay``): how late a reading is, the
prediction at the delayed state and its Jacobian, and what it buys on slow sensors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.signal import lfilter

from sea_multilink import SeaRobot
from sea_multilink.cli import main
from sea_multilink.config import bundled_config_path
from sea_multilink.estimation.arm_ekf import ArmEKF
from sea_multilink.estimation.ekf import backshift
from sea_multilink.estimation.estimator import EstimatorSettings, OnlineEstimator, estimate_log
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.log import write_log
from sea_multilink.sensors.accel_model import SensorGeometry, TreeAccelModel
from sea_multilink.sensors.lowpass import discrete_lowpass, latency_ticks, reading_delay


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("bandwidth", [20.0, 80.0, 250.0])
def test_reading_delay_is_the_impulse_responses_centre(order, bandwidth):
    """The DC group delay of the discrete filter equals the first moment of its impulse
    response (computed here with scipy's lfilter), plus the latency in whole ticks."""
    Ts = 0.002
    b, a = discrete_lowpass(bandwidth, order, Ts).transfer_function()
    imp = np.zeros(20000)
    imp[0] = 1.0
    h = lfilter(b, a, imp)
    centre = float(np.arange(len(h)) @ h / h.sum()) * Ts
    assert reading_delay(bandwidth, order, 0.0, Ts) == pytest.approx(centre, rel=1e-9, abs=1e-15)
    assert reading_delay(bandwidth, order, 0.0041, Ts) == pytest.approx(centre + 2 * Ts)
    if order == 1:
        alpha = np.exp(-2 * np.pi * bandwidth * Ts)
        assert reading_delay(bandwidth, 1, 0.0, Ts) == pytest.approx(alpha / (1 - alpha) * Ts)
    assert latency_ticks(0.001, 0.002) == 0 and latency_ticks(0.003, 0.002) == 2  # np.rint


def test_backshift_is_the_constant_jerk_past():
    """Φ(-d) x(t) = x(t - d) exactly for a cubic (constant jerk), and Φ(-d) Φ(d) = I."""
    c = np.array([0.3, -1.2, 2.5, 4.0])  # q = c0 + c1 t + c2 t² + c3 t³

    def x(t):
        return np.array([
            c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3,
            c[1] + 2 * c[2] * t + 3 * c[3] * t**2,
            2 * c[2] + 6 * c[3] * t,
            6 * c[3],
        ])  # fmt: skip

    for d in (0.0007, 0.004, 0.03):
        np.testing.assert_allclose(backshift(d) @ x(0.8), x(0.8 - d), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(backshift(d) @ backshift(-d), np.eye(4), atol=1e-15)


def _arm(robot: SeaRobot, delays: np.ndarray | None) -> ArmEKF:
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm"))
    assert est.arm is not None
    return ArmEKF(
        robot.config.Ts, est.settings.jerk_psd, est.arm.R, est.arm.tree, est.arm.joint,
        est.arm.col, delays=delays,
    )  # fmt: skip


@pytest.mark.parametrize("name", ["arm3", "tilt3"])
def test_delayed_prediction_and_its_jacobian(name):
    """With delays d_k (two different ones), sensor k is predicted by the undelayed tree
    model at Φ(-d_k) x (an independent evaluation, TreeAccelModel.evaluate), and H equals
    central differences of h in all four states of every joint (the jerk enters)."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    k = len(robot.sensor_names)
    delays = np.array([0.004, 0.0, 0.011][:k])
    arm = _arm(robot, delays)
    ref = TreeAccelModel(robot, SensorGeometry.from_robot(robot))
    rng = np.random.default_rng(4)
    x = rng.normal(size=(robot.n, 4)) * [0.5, 2.0, 5.0, 40.0]
    arm.x[:] = x
    arm.measurement()
    h, H = (a.copy() for a in arm.predicted)
    for s in range(k):
        xs = x @ backshift(delays[s]).T
        want = ref.evaluate(xs[:, :3], jacobian=False)[0][s]
        j, c0 = arm.joint[s], arm.col[s]
        np.testing.assert_allclose(h[j, c0 : c0 + 3], want, atol=1e-12)
    eps = 1e-6
    for i in range(robot.n):
        for c in range(4):
            xp, xm = x.copy(), x.copy()
            xp[i, c] += eps
            xm[i, c] -= eps
            arm.x[:] = xp
            arm.measurement()
            hp = arm.predicted[0].copy()
            arm.x[:] = xm
            arm.measurement()
            fd = (hp - arm.predicted[0]) / (2 * eps)
            np.testing.assert_allclose(
                H[:, :, 4 * i + c], fd, atol=2e-7 * max(1.0, np.abs(fd).max())
            )
    assert np.abs(H[:, 1:, 3::4]).max() > 0  # the jerk enters the delayed sensors
    arm0 = _arm(robot, None)  # no delay: the jerk does not enter
    arm0.x[:] = x
    arm0.measurement()
    assert np.all(arm0.predicted[1][:, :, 3::4] == 0.0)


def _slow_sensors(tmp_path: Path) -> SeaRobot:
    """arm3 with 20 Hz second-order accelerometers and one tick of latency (a MEMS part
    with its digital low-pass set low)."""
    src = bundled_config_path("arm3")
    raw = yaml.safe_load(src.read_text())
    raw["urdf"] = str((src.parent / raw["urdf"]).resolve())
    for a in raw["accelerometers"]:
        a.update(bandwidth=20.0, filter_order=2, latency=0.002)
    path = tmp_path / "arm3_slow.yaml"
    path.write_text(yaml.safe_dump(raw))
    return SeaRobot.from_yaml(str(path), calibrated=False)


@pytest.mark.parametrize("kind", ["arm", "joint"])
def test_modelling_the_delay_of_slow_sensors(tmp_path, kind):
    """Measured on a free 2 s excitation (no contact: DE is the false torque). Arm filter:
    modelling the readings' 12 ms delay lowers DE's error on every joint by at least 15 %
    and brings the NIS from far above its degrees of freedom (4) to below 5. Bank (measured
    offsets): the NIS of the downstream joints falls at least 2.5x (28 → 9, 45 → 14 when
    measured) and DE improves on the base and the elbow, but the shoulder's rises (0.152 →
    0.183 N·m measured; docs/estimation.md): bounded here at +25 %."""
    robot = _slow_sensors(tmp_path)
    log = run_scenario(robot, excitation(robot, duration=2.0), seed=1).log
    truth = log.truth
    assert truth is not None
    err, nis = {}, {}
    for on in (False, True):
        settings = EstimatorSettings.from_config(robot, filter=kind, sensor_delay=on)
        s = estimate_log(robot, log, settings)
        err[on] = np.sqrt(np.mean((s["tau_de"][200:] - truth.tau_ext[200:]) ** 2, axis=0))
        nis[on] = s["nis"][200:].mean(axis=0)
    if kind == "arm":
        assert np.all(err[True] < 0.85 * err[False]), (err[True], err[False])
        assert np.all(nis[False] > 10) and np.all(nis[True] < 5), (nis[False], nis[True])
    else:
        assert np.all(nis[True][1:] < nis[False][1:] / 2.5), (nis[False], nis[True])
        assert err[True][0] < err[False][0] and err[True][2] < 0.9 * err[False][2]
        assert err[True][1] < 1.25 * err[False][1], (err[True], err[False])


def test_cli_estimate_names_late_readings_and_takes_the_flag(tmp_path, capsys):
    robot = _slow_sensors(tmp_path)
    cfg = str(tmp_path / "arm3_slow.yaml")
    log = tmp_path / "exc.csv"
    write_log(log, run_scenario(robot, excitation(robot, duration=0.4), seed=2).log)
    assert main(["estimate", cfg, str(log), "--out", str(tmp_path / "e1.csv"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert out.count("ms late") == 3 and "--sensor-delay" in out
    assert "acc_link1's readings are 12 ms late" in out  # 1 tick + the filter's √2/(2π 20 Hz)
    args = ["estimate", cfg, str(log), "--out", str(tmp_path / "e2.csv"), "--sensor-delay"]
    assert main([*args, "--quiet"]) == 0
    assert "ms late" not in capsys.readouterr().out
