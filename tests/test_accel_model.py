"""The accelerometer measurement model and the offset propagation against Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest
from pinocchio_reference import specific_force as pinocchio_specific_force
from scipy.spatial.transform import Rotation

from sea_multilink import SeaRobot
from sea_multilink.estimation.offsets import OffsetPropagator
from sea_multilink.sensors.accel_model import (
    SensorGeometry,
    TreeAccelModel,
    affine_in_mount,
    mount_jacobian,
    predict_specific_force,
)


@pytest.fixture(scope="module", params=["paper_rig", "arm3", "panda", "tilt3"])
def robot(request):
    return SeaRobot.from_yaml(request.param, calibrated=False)


def _random_state(robot, rng):
    q = rng.uniform(robot.q_lower, robot.q_upper) if robot.n > 1 else rng.uniform(-1, 1, 1)
    q = np.clip(q, -3.0, 3.0)
    return q, rng.normal(0, 1.5, robot.n), rng.normal(0, 20, robot.n)


@pytest.mark.parametrize("mode", ["model", "measured"])
def test_model_equals_pinocchio_specific_force(robot, mode):
    """h(x) of every sensor, with the offsets propagated from the true upstream states (or,
    in measured mode, from the noise-free upstream accelerometers), equals Pinocchio's frame
    acceleration minus gravity in the sensor frame, plus bias: an independent computation
    (forwardKinematics + getFrameClassicalAcceleration) of the same physical quantity."""
    rng = np.random.default_rng(3)
    geom = SensorGeometry.from_robot(robot)
    prop = OffsetPropagator(robot, geom, mode)
    for _ in range(5):
        q, dq, ddq = _random_state(robot, rng)
        truth = pinocchio_specific_force(robot, q, dq, ddq) + geom.bias
        prop.update(q, dq, ddq, truth)
        x = np.column_stack([q, dq, ddq])
        h, _ = predict_specific_force(geom, x, prop.w_P, prop.dw_P, prop.a_P)
        np.testing.assert_allclose(h, truth, atol=1e-9)
        if mode == "measured":
            assert prop.n_measured == int(np.sum(prop.upstream_sensor >= 0))


def test_simulators_sensor_model_equals_pinocchio(robot):
    """The whole-tree model as the simulator's sensors evaluate it (TreeAccelModel on
    SensorGeometry.on_bodies, bias included, no Jacobian), and with its Jacobian as the arm
    filter evaluates it, equals Pinocchio's getFrameClassicalAcceleration minus gravity
    rotated into the sensor frame, plus bias, at random states: on the rig, arm3, the Panda
    and tilt3 (a non-trivial rpy on every joint origin, a tilted axis, a sensor 1.5 cm from
    the base axis, URDF- and DH-form mounts, a second-order sensor filter)."""
    rng = np.random.default_rng(11)
    m = len(robot.sensor_names)
    geom = SensorGeometry.on_bodies(robot, bias=rng.normal(0, 0.1, (m, 3)))
    tree = TreeAccelModel(robot, geom)
    for _ in range(8):
        q, dq, ddq = _random_state(robot, rng)
        truth = pinocchio_specific_force(robot, q, dq, ddq) + geom.bias
        x = np.column_stack([q, dq, ddq])
        np.testing.assert_allclose(tree.evaluate(x, jacobian=False)[0], truth, atol=1e-9)
        np.testing.assert_allclose(tree.evaluate(x)[0], truth, atol=1e-9)
    assert np.max(np.abs(truth)) > 1.0  # a state that moves every sensor


@pytest.mark.parametrize("name", ["arm3", "panda"])  # the rig has no upstream sensor
def test_measured_mode_uses_the_upstream_sensor(name):
    """A bias error on an upstream sensor moves the downstream joint's offset by exactly
    that error rotated into its parent frame."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    has_upstream = np.nonzero(
        OffsetPropagator(robot, SensorGeometry.from_robot(robot), "measured").upstream_sensor >= 0
    )[0]
    assert has_upstream.size
    rng = np.random.default_rng(4)
    geom = SensorGeometry.from_robot(robot)
    q, dq, ddq = _random_state(robot, rng)
    readings = pinocchio_specific_force(robot, q, dq, ddq) + geom.bias
    i = int(has_upstream[0])
    prop = OffsetPropagator(robot, geom, "measured")
    prop.update(q, dq, ddq, readings)
    base = prop.a_P[i].copy()
    k = prop.upstream_sensor[i]
    readings[k] += np.array([0.1, -0.2, 0.3])
    prop.update(q, dq, ddq, readings)
    shift = prop.XR[i].T @ geom.R0[k] @ np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(prop.a_P[i] - base, shift, atol=1e-12)


def test_jacobian_matches_finite_differences(robot):
    rng = np.random.default_rng(5)
    geom = SensorGeometry.from_robot(robot)
    n = robot.n
    # offsets as free inputs: random parent-frame motion and specific force
    w_P, dw_P, a_P = rng.normal(0, 1, (n, 3)), rng.normal(0, 5, (n, 3)), rng.normal(0, 9, (n, 3))
    x = np.column_stack([rng.uniform(-2, 2, n), rng.normal(0, 2, n), rng.normal(0, 20, n)])
    _, H = predict_specific_force(geom, x, w_P, dw_P, a_P)
    eps = 1e-6
    for c in range(3):
        xp, xm = x.copy(), x.copy()
        xp[:, c] += eps
        xm[:, c] -= eps
        hp, _ = predict_specific_force(geom, xp, w_P, dw_P, a_P, jacobian=False)
        hm, _ = predict_specific_force(geom, xm, w_P, dw_P, a_P, jacobian=False)
        np.testing.assert_allclose(H[:, :, c], (hp - hm) / (2 * eps), atol=1e-6, rtol=1e-6)


def test_the_rig_model_is_the_papers_eq_16():
    """Single joint, fixed base: h = S_R_{i-1}(q) (a_S + g) + b with Eq. 14-16 written out."""
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    geom = SensorGeometry.from_robot(robot)
    prop = OffsetPropagator(robot, geom, "model")
    mount = robot.config.accelerometers[0].mount
    # d_S (along the axis) appears in neither Eq. 14 nor Eq. 16: it does not move the reading
    tS, rS, aS = mount.theta_S, mount.r_S, mount.alpha_S
    g_P = -prop.XR[0].T @ robot.model.gravity.linear  # specific force of gravity in {i-1}
    for q, dq, ddq in [(0.3, 1.2, -4.0), (-1.0, -0.5, 7.0)]:
        prop.update(np.array([q]), np.array([dq]), np.array([ddq]))
        h, _ = predict_specific_force(geom, np.array([[q, dq, ddq]]), prop.w_P, prop.dw_P, prop.a_P)
        qq = tS + q
        a = (
            rS * np.array([-np.sin(qq), np.cos(qq), 0.0]) * ddq
            + rS * np.array([-np.cos(qq), -np.sin(qq), 0.0]) * dq**2
        )  # Eq. 14 (with q̇², the paper prints q̇)
        ca, sa = np.cos(aS), np.sin(aS)
        S_R = np.array(
            [
                [np.cos(qq), np.sin(qq), 0],
                [-np.sin(qq) * ca, np.cos(qq) * ca, sa],
                [np.sin(qq) * sa, -np.cos(qq) * sa, ca],
            ]
        )  # Eq. 16
        np.testing.assert_allclose(h[0], S_R @ (a + g_P) + geom.bias[0], atol=1e-12)


Y_URDF = """<?xml version="1.0"?>
<robot name="y_tree">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/>
  </joint>
  <link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0.05 0" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/>
  </joint>
  <link name="l2"><inertial><origin xyz="0.15 0 0"/><mass value="1"/>
    <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j3" type="continuous">
    <parent link="l1"/><child link="l3"/>
    <origin xyz="0.2 -0.05 0" rpy="0 0.2 -0.4"/><axis xyz="0.6 0.8 0"/>
  </joint>
  <link name="l3"><inertial><origin xyz="0 0.1 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.01"/></inertial></link>
</robot>
"""


def test_branching_tree(tmp_path):
    """A Y-shaped tree (two branches from link 1, one with an unaligned continuous joint):
    each branch's offsets come from its own parent chain, in both modes."""
    from sea_multilink.config import parse_config

    (tmp_path / "y.urdf").write_text(Y_URDF)
    sea = dict(stiffness=500.0, motor_inertia=0.1, motor_viscous=0.1, motor_coulomb=0.1,
               link_viscous=0.01, gear_ratio=50.0, motor_encoder_bits=14, link_encoder_bits=16,
               torque_limit=30.0)  # fmt: skip
    acc = dict(noise=0.01, range=40.0, resolution=0.0, rate=500.0, bandwidth=250.0)
    cfg = parse_config(
        {
            "name": "y",
            "urdf": "y.urdf",
            "Ts": 0.002,
            "joints": [{"name": n, **sea} for n in ("j1", "j2", "j3")],
            "accelerometers": [
                {"name": f"a{i}", "link": f"l{i}", "joint": f"j{i}",
                 "mount": {"xyz": [0.1 * i, 0.02, -0.03], "rpy": [0.1, 0.2 * i, 0.0]},
                 "bias": [0.01 * i, 0.0, -0.02], **acc}
                for i in (1, 2, 3)
            ],
        },
        tmp_path / "y.yaml",
    )  # fmt: skip
    robot = SeaRobot(cfg)
    assert list(robot.model.parents)[1:] == [0, 1, 1]
    geom = SensorGeometry.from_robot(robot)
    rng = np.random.default_rng(8)
    for mode in ("model", "measured"):
        prop = OffsetPropagator(robot, geom, mode)
        assert list(prop.upstream_sensor) == [-1, 0, 0]
        for _ in range(4):
            q, dq, ddq = rng.uniform(-2, 2, 3), rng.normal(0, 2, 3), rng.normal(0, 20, 3)
            truth = pinocchio_specific_force(robot, q, dq, ddq) + geom.bias
            prop.update(q, dq, ddq, truth)
            h, _ = predict_specific_force(
                geom, np.column_stack([q, dq, ddq]), prop.w_P, prop.dw_P, prop.a_P
            )
            np.testing.assert_allclose(h, truth, atol=1e-9)


def test_affine_in_mount_equals_pinocchio(robot):
    """Calibration's form h = R0ᵀ (A + L p0) + b at random states equals Pinocchio's classical
    acceleration of the sensor frame minus gravity, in the sensor frame, plus the bias; and
    its mount Jacobians equal finite differences."""
    geom = SensorGeometry.from_robot(robot)
    prop = OffsetPropagator(robot, geom, "model")
    rng = np.random.default_rng(7)
    N, n = 5, robot.n
    X, wP, dwP, aP = (np.empty((N, n, 3)) for _ in range(4))
    truth = np.empty((N, len(geom.joint), 3))
    for t in range(N):
        q, dq, ddq = _random_state(robot, rng)
        X[t] = np.column_stack([q, dq, ddq])
        prop.update_from_states(X[t], None)
        wP[t], dwP[t], aP[t] = prop.w_P, prop.dw_P, prop.a_P
        truth[t] = pinocchio_specific_force(robot, q, dq, ddq) + geom.bias
    for k in range(len(geom.joint)):
        A, L = affine_in_mount(int(geom.joint[k]), geom.axis[k], X, wP, dwP, aP)
        f, dp, dphi = mount_jacobian(A, L, geom.p0[k], geom.R0[k])
        np.testing.assert_allclose(f + geom.bias[k], truth[:, k], atol=1e-9)
        e = 1e-6
        for i in range(3):
            d = np.zeros(3)
            d[i] = e
            fp, _, _ = mount_jacobian(A, L, geom.p0[k] + d, geom.R0[k])
            fm, _, _ = mount_jacobian(A, L, geom.p0[k] - d, geom.R0[k])
            np.testing.assert_allclose((fp - fm) / (2 * e), dp[:, :, i], atol=1e-6)
            Rp = geom.R0[k] @ Rotation.from_rotvec(d).as_matrix()
            Rm = geom.R0[k] @ Rotation.from_rotvec(-d).as_matrix()
            fp, _, _ = mount_jacobian(A, L, geom.p0[k], Rp)
            fm, _, _ = mount_jacobian(A, L, geom.p0[k], Rm)
            np.testing.assert_allclose((fp - fm) / (2 * e), dphi[:, :, i], atol=1e-5)
