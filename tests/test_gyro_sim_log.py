"""Gyroscopes in the simulator's sensors and in the log format."""

from __future__ import annotations

import numpy as np
import pytest

from sea_multilink import SeaRobot
from sea_multilink.config import load_config, with_gyros
from sea_multilink.errors import LogFormatError
from sea_multilink.log import read_log, write_log
from sea_multilink.sensors.gyro_model import GyroGeometry, TreeGyroModel
from sea_multilink.sim.simulator import Simulator

BIAS = np.array([[0.01, -0.02, 0.005], [0.0, 0.015, -0.01], [-0.01, 0.0, 0.02]])


def _run(cfg, duration=0.4, dq0=(1.0, -0.6, 0.9)):
    sim = Simulator(SeaRobot(cfg), contacts=False)
    sim.reset(dq0=list(dq0))
    return sim.run(lambda m: np.zeros(len(dq0)), duration).log


@pytest.fixture(scope="module")
def arm3_gyro_runs():
    cfg = load_config("arm3")
    spec = {"noise": 0.05, "range": 35.0, "bandwidth": 1000.0}
    return _run(cfg), _run(with_gyros(cfg, spec, bias=BIAS)), cfg


def test_gyros_do_not_change_the_other_streams(arm3_gyro_runs):
    """A config without gyros simulates exactly as before (the gyros draw from a generator of
    their own): every other column is bit-identical with and without gyros."""
    plain, gyro, _ = arm3_gyro_runs
    assert plain.gyro is None and gyro.gyro is not None
    for name in ("q", "theta", "tau_m", "acc", "tau_ext_ref"):
        np.testing.assert_array_equal(getattr(plain, name), getattr(gyro, name))
    np.testing.assert_array_equal(plain.truth.dq, gyro.truth.dq)


def test_simulated_gyro_reads_the_model_plus_bias_and_noise(arm3_gyro_runs):
    """The simulated gyro minus the model at the true state (one tick of a 1 kHz filter's
    lag aside) has the configured bias as its mean and the configured noise as its std."""
    _, log, cfg = arm3_gyro_runs
    robot = SeaRobot(with_gyros(cfg, {"noise": 0.05, "range": 35.0}, bias=BIAS))
    model = TreeGyroModel(robot, GyroGeometry.from_robot(robot, bias=np.zeros((3, 3))))
    X = np.stack([log.truth.q, log.truth.dq], axis=2)
    pred = np.array([model.evaluate(x, jacobian=False)[0].copy() for x in X])
    err = (log.gyro - pred)[20:]  # the filter has settled
    assert np.isfinite(err).mean() > 0.9  # the accelerometers' rate, 500 Hz at Ts = 2 ms
    np.testing.assert_allclose(np.nanmean(err, axis=0), BIAS, atol=0.02)
    assert 0.04 < float(np.nanstd(err - BIAS)) < 0.07
    assert np.max(np.abs(pred)) > 0.5


def test_gyro_saturates_at_its_range():
    cfg = with_gyros(load_config("arm3"), {"noise": 0.0, "range": 0.3})
    log = _run(cfg, duration=0.1)
    assert np.nanmax(np.abs(log.gyro)) == pytest.approx(0.3)


def test_log_round_trip_with_gyros(tmp_path, arm3_gyro_runs):
    """gyro.<sensor>.x|y|z round-trip bit-identically, with a robot and without; a log with
    gyros on some sensors only writes and reads those; logs without gyro columns read
    gyro = None."""
    plain, log, cfg = arm3_gyro_runs
    robot = SeaRobot(cfg)  # a robot whose config has no gyros still reads gyro columns
    p = write_log(tmp_path / "g.csv", log)
    for back in (read_log(p, robot), read_log(p)):
        np.testing.assert_array_equal(back.gyro, log.gyro)
        np.testing.assert_array_equal(back.acc, log.acc)
    g = log.gyro.copy()
    g[:, 1] = np.nan
    some = type(log)(**{**{f: getattr(log, f) for f in log.__dataclass_fields__}, "gyro": g})
    assert some.gyro_sensors == ("acc_link1", "acc_link3")
    assert [c for c in some.columns if c.startswith("gyro.")] == [
        f"gyro.{s}.{a}" for s in ("acc_link1", "acc_link3") for a in "xyz"
    ]
    back = read_log(write_log(tmp_path / "some.csv", some), robot)
    np.testing.assert_array_equal(back.gyro, g)
    assert read_log(write_log(tmp_path / "p.csv", plain), robot).gyro is None


def test_bad_gyro_columns_are_named(tmp_path, arm3_gyro_runs):
    _, log, cfg = arm3_gyro_runs
    df = log.to_dataframe()
    df.drop(columns=["gyro.acc_link2.y"]).to_csv(tmp_path / "a.csv", index=False)
    with pytest.raises(LogFormatError, match=r"gyro.acc_link2.y.*all three"):
        read_log(tmp_path / "a.csv", SeaRobot(cfg))
    df.rename(columns={f"gyro.acc_link2.{a}": f"gyro.imu9.{a}" for a in "xyz"}).to_csv(
        tmp_path / "b.csv", index=False
    )
    with pytest.raises(LogFormatError, match=r"unknown columns.*gyro.imu9.x"):
        read_log(tmp_path / "b.csv", SeaRobot(cfg))
    with pytest.raises(LogFormatError, match=r"gyro columns.*gyro.imu9.x.*name no sensor"):
        read_log(tmp_path / "b.csv")
