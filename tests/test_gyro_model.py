"""The gyroscope model against Pinocchio's frame velocity, its Jacobian against finite
differences, and its config."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sea_multilink import SeaRobot
from sea_multilink.config import load_config, parse_config, with_gyros
from sea_multilink.errors import ConfigError
from sea_multilink.sensors.gyro_model import GyroGeometry, TreeGyroModel

GYRO = {"noise": 0.03, "range": 35.0}


@pytest.fixture(scope="module", params=["panda", "tilt3", "arm3"])
def robot(request):
    cfg = load_config(request.param)
    m = len(cfg.accelerometers)
    bias = np.random.default_rng(5).normal(0, 0.02, (m, 3))
    return SeaRobot(with_gyros(cfg, GYRO, bias=bias))


def _random_state(robot, rng):
    q = np.clip(rng.uniform(robot.q_lower, robot.q_upper), -3.0, 3.0)
    return q, rng.normal(0, 1.5, robot.n)


def test_model_equals_pinocchio_frame_velocity(robot):
    """h = R_Sᵀ ω + b equals Pinocchio's getFrameVelocity(..., LOCAL).angular of each sensor
    frame plus the configured bias, at random states (the Panda; tilt3: rotated joint origins,
    a tilted axis)."""
    rng = np.random.default_rng(7)
    geom = GyroGeometry.from_robot(robot)
    assert len(geom.sensor) == len(robot.sensor_names) > 0
    model = TreeGyroModel(robot, geom)
    data = robot.model.createData()
    for _ in range(8):
        q, dq = _random_state(robot, rng)
        pin.forwardKinematics(robot.model, data, q, dq)
        truth = (
            np.array(
                [
                    pin.getFrameVelocity(
                        robot.model, data, robot.sensor_frame_ids[k], pin.LOCAL
                    ).angular
                    for k in geom.sensor
                ]
            )
            + geom.bias
        )
        h, _ = model.evaluate(np.column_stack([q, dq]), jacobian=False)
        np.testing.assert_allclose(h, truth, atol=1e-12)
        np.testing.assert_allclose(model.evaluate(np.column_stack([q, dq]))[0], truth, atol=1e-12)
    assert np.max(np.abs(truth - geom.bias)) > 0.5  # a state that turns every sensor


def test_jacobian_matches_finite_differences(robot):
    """∂h/∂(q, q̇) by the compiled forward-mode recursion against central differences; the
    q̈ columns are zero, and h is linear in q̇ (H_q̇ q̇ + b = h)."""
    rng = np.random.default_rng(8)
    model = TreeGyroModel(robot, GyroGeometry.from_robot(robot))
    eps = 1e-6
    for _ in range(3):
        q, dq = _random_state(robot, rng)
        x = np.column_stack([q, dq, np.zeros(robot.n)])
        h0, H = model.evaluate(x)
        h0, H = h0.copy(), H.copy()
        fd = np.zeros_like(H)
        for j in range(robot.n):
            for c in range(2):
                xp, xm = x.copy(), x.copy()
                xp[j, c] += eps
                xm[j, c] -= eps
                hp = model.evaluate(xp, jacobian=False)[0].copy()
                hm = model.evaluate(xm, jacobian=False)[0].copy()
                fd[:, :, c, j] = (hp - hm) / (2 * eps)
        np.testing.assert_allclose(H, fd, atol=1e-7)
        assert np.all(H[:, :, 2, :] == 0.0)
        lin = np.einsum("krj,j->kr", H[:, :, 1, :], dq) + model.geometry.bias
        np.testing.assert_allclose(lin, h0, atol=1e-12)
        assert np.max(np.abs(H[:, :, 0, :])) > 0.1  # the q columns are not trivially zero


def test_gyro_config_defaults_and_errors():
    """A gyro's rate, bandwidth, filter order and latency default to its accelerometer's;
    bad values name the file, the key, the value and what is allowed; configs without gyros
    load unchanged (no gyro)."""
    cfg = load_config("arm3")
    assert all(a.gyro is None for a in cfg.accelerometers)
    g = with_gyros(cfg, {"noise": 0.03, "range": 35.0, "latency": 0.002}).accelerometers[1]
    a = cfg.accelerometers[1]
    assert g.gyro is not None
    assert (g.gyro.rate, g.gyro.bandwidth, g.gyro.filter_order) == (
        a.rate,
        a.bandwidth,
        a.filter_order,
    )
    assert g.gyro.latency == 0.002
    data = cfg.model_dump(exclude={"path"})
    data["accelerometers"][0]["gyro"] = {"noise": 0.03, "range": -1.0}
    with pytest.raises(ConfigError, match=r"accelerometers\[0\]\.gyro\.range.*-1\.0.*greater"):
        parse_config(data, "arm.yaml")
    data["accelerometers"][0]["gyro"] = {"noise": 0.03, "range": 35.0, "rates": 100.0}
    with pytest.raises(ConfigError, match=r"gyro\.rates.*unknown key.*allowed keys.*'rate'"):
        parse_config(data, "arm.yaml")
    with pytest.raises(ConfigError, match=r"arm.yaml.*gyro"):
        parse_config(data, "arm.yaml")
