"""Physics of SeaRobot, checked by identities and by independent computations.

- the rig against the paper's Table 4 (Eq. 4) and its accelerometer against Eq. 11-16;
- arm3, tilt3 and the Panda: M symmetric positive definite, Ṁ - 2C skew-symmetric,
  RNEA = M q̈ + C q̇ + g, ABA inverts RNEA;
- the accelerometer model (sea_multilink.sensors) on the robot's sensor frames against the
  paper's Eq. 13-16 and second differences of each sensor's world position;
- the bundled robots' design figures (highest elastic mode, unaligned elbow axis, plates).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
import yaml

from sea_multilink import InputError, SeaRobot
from sea_multilink.config import DhMount, XyzRpyMount
from sea_multilink.experiments.scenarios import contact_angle
from sea_multilink.robot import mount_placement
from sea_multilink.sensors.accel_model import SensorGeometry, TreeAccelModel

READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])  # the Panda's "ready" pose

# Table 4 of the paper
J_LINK, MGL_X, MGL_Y = 0.3867, 9.7868, -0.0341


def model_specific_force(robot: SeaRobot, q: object, dq: object, ddq: object) -> np.ndarray:
    """The library's accelerometer model (what the simulator's sensors read), without bias."""
    geom = SensorGeometry.on_bodies(robot, bias=np.zeros((len(robot.sensor_names), 3)))
    x = np.column_stack([np.asarray(v, float).reshape(robot.n) for v in (q, dq, ddq)])
    return TreeAccelModel(robot, geom).evaluate(x, jacobian=False)[0].copy()


@pytest.fixture(scope="module")
def rig() -> SeaRobot:
    return SeaRobot.from_yaml("paper_rig", calibrated=False)


@pytest.fixture(scope="module")
def arm3() -> SeaRobot:
    return SeaRobot.from_yaml("arm3", calibrated=False)


@pytest.fixture(scope="module")
def tilt3() -> SeaRobot:
    return SeaRobot.from_yaml("tilt3", calibrated=False)


@pytest.fixture(scope="module")
def panda() -> SeaRobot:
    return SeaRobot.from_yaml("panda", calibrated=False)


@pytest.fixture(params=["paper_rig", "arm3", "tilt3", "panda"])
def any_robot(request: pytest.FixtureRequest) -> SeaRobot:
    return request.getfixturevalue({"paper_rig": "rig"}.get(request.param, request.param))


@pytest.fixture(params=["arm3", "tilt3", "panda"])
def multi(request: pytest.FixtureRequest) -> SeaRobot:
    return request.getfixturevalue(request.param)


def random_q(robot: SeaRobot, rng: np.random.Generator) -> np.ndarray:
    """A configuration inside the joint limits (limits clipped to ±pi)."""
    lo = np.maximum(robot.q_lower, -math.pi)
    hi = np.minimum(robot.q_upper, math.pi)
    return rng.uniform(lo, hi)


def rotz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def eq11(theta: float, alpha: float) -> np.ndarray:
    """R_S0 of the paper's Eq. 11, entry by entry."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [0.0, sa, ca]])


def omega_max(robot: SeaRobot, q: np.ndarray) -> float:
    """Highest elastic mode [rad/s] of the elastic-joint model linearised at q (gravity's
    stiffness neglected): generalised eigenvalues of [[K, -K], [-K, K]] against
    blkdiag(M(q), J_m)."""
    K = np.diag(robot.K)
    lam = scipy.linalg.eigh(
        np.block([[K, -K], [-K, K]]),
        scipy.linalg.block_diag(robot.mass_matrix(q), np.diag(robot.J_m)),
        eigvals_only=True,
    )
    return float(np.sqrt(lam.max()))


# --------------------------------------------------------------------- the paper's rig
def test_rig_gravity_and_inertia_match_table_4(rig: SeaRobot) -> None:
    rng = np.random.default_rng(4)
    for q in [0.0, math.pi / 2, -math.pi / 2, math.pi, *rng.uniform(-math.pi, math.pi, 6)]:
        g = rig.gravity_torque([q])
        assert g == pytest.approx([MGL_X * math.sin(q) - MGL_Y * math.cos(q)], abs=1e-9)
        assert rig.mass_matrix([q]) == pytest.approx(np.array([[J_LINK]]), abs=1e-12)


def test_rig_load_torque_at_90_degrees(rig: SeaRobot) -> None:
    # Table 1's "load torque (q = 90°)": g(pi/2) = mgl_x.
    assert rig.gravity_torque([math.pi / 2])[0] == pytest.approx(MGL_X, abs=1e-9)


def test_rig_sensor_at_rest_reads_g_along_up(rig: SeaRobot) -> None:
    q = np.zeros(1)
    f = model_specific_force(rig, q, q, q)[0]
    assert np.linalg.norm(f) == pytest.approx(9.81, abs=1e-12)
    # Expressed in the world, the reading is +|g| straight up.
    R = rig.sensor_placement(q, "acc").rotation
    assert R @ f == pytest.approx([0.0, 0.0, 9.81], abs=1e-12)
    # The link hangs down along the joint frame's x axis and the sensor is only slightly
    # rotated from it (theta_S = 0.05, alpha_S = 0.1): its x axis reads about -|g|.
    assert f[0] < -9.7


def joint_frame(robot: SeaRobot, q: np.ndarray, joint: str) -> pin.SE3:
    return robot.frame_placement(q, robot.model.getFrameId(joint, pin.FrameType.JOINT))


def test_rig_dh_mount_position_and_rotation_eq_11_12(rig: SeaRobot) -> None:
    m = rig.config.accelerometers[0].mount
    assert isinstance(m, DhMount)
    q = np.zeros(1)
    T = joint_frame(rig, q, "joint").actInv(rig.sensor_placement(q, "acc"))
    r, t, d, a = m.r_S, m.theta_S, m.d_S, m.alpha_S
    assert T.translation == pytest.approx([r * math.cos(t), r * math.sin(t), d], abs=1e-12)
    assert T.rotation == pytest.approx(eq11(t, a), abs=1e-12)
    # Eq. 10 as printed (Rotz(theta) ... Rotz(alpha)) is not what is built (DESIGN.md pitfall).
    assert not np.allclose(T.rotation, rotz(t) @ rotz(a), atol=1e-3)


def test_dh_mount_matrix_is_rotz_rotx() -> None:
    rng = np.random.default_rng(11)
    for _ in range(5):
        t, a = rng.uniform(-math.pi, math.pi, 2)
        d, r = rng.uniform(-0.5, 0.5, 2)
        T = mount_placement(DhMount(theta_S=t, d_S=d, r_S=r, alpha_S=a), np.array([0, 0, 1.0]))
        Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
        assert T.rotation == pytest.approx(eq11(t, a), abs=1e-12)
        assert T.rotation == pytest.approx(rotz(t) @ Rx, abs=1e-12)
        assert T.translation == pytest.approx([r * math.cos(t), r * math.sin(t), d], abs=1e-12)


def test_xyz_rpy_mount_is_the_urdf_convention() -> None:
    # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
    roll, pitch, yaw = 0.3, -0.2, 1.1
    T = mount_placement(XyzRpyMount(xyz=(0.1, 0.2, 0.3), rpy=(roll, pitch, yaw)), np.ones(3))
    R = pin.utils.rotate("z", yaw) @ pin.utils.rotate("y", pitch) @ pin.utils.rotate("x", roll)
    assert T.rotation == pytest.approx(R, abs=1e-12)
    assert T.translation == pytest.approx([0.1, 0.2, 0.3])


def test_rig_specific_force_matches_the_papers_eq_13_to_16(rig: SeaRobot) -> None:
    """f = R_S0ᵀ Rz(q)ᵀ (a_S - R_w,i-1ᵀ g_w) with a_S from Eq. 14 (its last term is q̇², not q̇,
    which is a typo in the paper), in the fixed joint frame {i-1}."""
    m = rig.config.accelerometers[0].mount
    assert isinstance(m, DhMount)
    r, t, d, a = m.r_S, m.theta_S, m.d_S, m.alpha_S
    R_S0 = eq11(t, a)
    R_w_fixed = joint_frame(rig, np.zeros(1), "joint").rotation  # {i-1} = joint frame at q = 0
    g_w = np.array(rig.config.gravity)
    rng = np.random.default_rng(13)
    for q, dq, ddq in rng.uniform([-3, -5, -30], [3, 5, 30], size=(8, 3)):
        qp = t + q  # Eq. 17
        J_S = np.array([-r * math.sin(qp), r * math.cos(qp), 0.0])  # Eq. 13
        a_S = J_S * ddq + np.array([-r * math.cos(qp), -r * math.sin(qp), 0.0]) * dq**2
        expected = R_S0.T @ rotz(q).T @ (a_S - R_w_fixed.T @ g_w)
        got = model_specific_force(rig, [q], [dq], [ddq])[0]
        assert got == pytest.approx(expected, abs=1e-10)
        # ... and the sensor origin sits at Rz(q) p_S0 in {i-1} (Eq. 13's position).
        p = joint_frame(rig, np.zeros(1), "joint").actInv(rig.sensor_placement([q], "acc"))
        p_S0 = np.array([r * math.cos(t), r * math.sin(t), d])
        assert p.translation == pytest.approx(rotz(q) @ p_S0, abs=1e-12)


# --------------------------------------------------------------------- multi-joint identities
def test_mass_matrix_symmetric_positive_definite(multi: SeaRobot) -> None:
    rng = np.random.default_rng(1)
    for _ in range(10):
        M = multi.mass_matrix(random_q(multi, rng))
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 1e-5


def test_mdot_minus_2c_is_skew_symmetric(multi: SeaRobot) -> None:
    rng = np.random.default_rng(2)
    h = 1e-6  # central difference of M along dq: error O(h²) ~ 1e-12, round-off ~ 1e-10
    for _ in range(6):
        q = random_q(multi, rng)
        dq = rng.uniform(-2, 2, multi.n)
        Mdot = (multi.mass_matrix(q + h * dq) - multi.mass_matrix(q - h * dq)) / (2 * h)
        N = Mdot - 2 * multi.coriolis_matrix(q, dq)
        scale = np.abs(Mdot).max()
        assert scale > 1e-2  # the test has something to check
        assert np.abs(N + N.T).max() < 1e-7 * max(scale, 1.0)
        # and C q̇ is the velocity product of RNEA
        c = multi.inverse_dynamics(q, dq, np.zeros(multi.n)) - multi.gravity_torque(q)
        assert multi.coriolis_matrix(q, dq) @ dq == pytest.approx(c, abs=1e-9)


def test_inverse_dynamics_is_m_ddq_plus_c_dq_plus_g(multi: SeaRobot) -> None:
    rng = np.random.default_rng(3)
    for _ in range(6):
        q = random_q(multi, rng)
        dq, ddq = rng.uniform(-2, 2, (2, multi.n))
        expected = (
            multi.mass_matrix(q) @ ddq + multi.coriolis_matrix(q, dq) @ dq + multi.gravity_torque(q)
        )
        assert multi.inverse_dynamics(q, dq, ddq) == pytest.approx(expected, abs=1e-9)


def test_forward_dynamics_inverts_inverse_dynamics(multi: SeaRobot) -> None:
    rng = np.random.default_rng(5)
    for _ in range(6):
        q = random_q(multi, rng)
        dq, ddq = rng.uniform(-2, 2, (2, multi.n))
        tau = multi.inverse_dynamics(q, dq, ddq)
        assert multi.forward_dynamics(q, dq, tau) == pytest.approx(ddq, abs=1e-8)
        tau2 = rng.uniform(-5, 5, multi.n)
        assert multi.inverse_dynamics(q, dq, multi.forward_dynamics(q, dq, tau2)) == (
            pytest.approx(tau2, abs=1e-8)
        )


def test_gravity_is_the_gradient_of_the_potential_energy(multi: SeaRobot) -> None:
    rng = np.random.default_rng(6)
    q = random_q(multi, rng)
    z = np.zeros(multi.n)
    h = 1e-6
    grad = [
        (multi.energy(q + h * e, z, q + h * e, z) - multi.energy(q - h * e, z, q - h * e, z))
        / (2 * h)
        for e in np.eye(multi.n)
    ]
    assert multi.gravity_torque(q) == pytest.approx(np.array(grad), abs=1e-6)


# --------------------------------------------------------------------- accelerometers vs FD
def test_specific_force_matches_second_differences_of_the_sensor_position(
    any_robot: SeaRobot,
) -> None:
    """q(t) = q0 + A sin(w t + phi); p̈(t) by central differences of the sensor's world position.

    Tolerance: the central second difference with step h has truncation error
    h²/12 |p⁽⁴⁾| + O(h⁴) and round-off about 4 eps |p| / h² (~1e-7 m/s² for |p| ~ 1 m and
    h = 1e-4 s). The truncation error is measured, not guessed: the step-2h estimate carries
    4x the error of the step-h one, so |FD(h) - FD(2h)| ~ 3 x error(h), which is asserted below
    3e-6, i.e. error(h) <= 1e-6. (An a-priori bound: A <= 0.4 rad and w <= 3 rad/s give
    |q̇| <= 1.2, |q̈| <= 3.6, |q⁽³⁾| <= 11, |q⁽⁴⁾| <= 33; with lever arms below 1.2 m each joint
    contributes |p⁽⁴⁾| <~ 200 m/s⁴, i.e. ~2e-7 m/s² of error.) The match is then asserted to
    1e-5 m/s², ten times truncation plus round-off, against a signal of O(1-10) m/s²
    (gravity is 9.81; the dynamic part is asserted > 0.1). Measured here: mismatch ~4e-8 m/s²;
    using Pinocchio's spatial instead of the classical acceleration (ω × v missing) gives
    mismatches of 1e-3 to 4 m/s², so the test sees that error.
    """
    robot = any_robot
    rng = np.random.default_rng(7)
    n = robot.n
    q0 = READY if robot.config.name == "panda" else random_q(robot, rng) * 0.5
    A = rng.uniform(0.1, 0.4, n)
    w = rng.uniform(1.0, 3.0, n)
    phi = rng.uniform(0, 2 * math.pi, n)
    g = np.array(robot.config.gravity)
    h = 1e-4

    def q_of(t: float) -> np.ndarray:
        return q0 + A * np.sin(w * t + phi)

    largest_dynamic = 0.0
    for t in rng.uniform(0.0, 3.0, 4):
        dq = A * w * np.cos(w * t + phi)
        ddq = -A * w**2 * np.sin(w * t + phi)
        f = model_specific_force(robot, q_of(t), dq, ddq)
        for k, name in enumerate(robot.sensor_names):
            p = {s: robot.sensor_placement(q_of(t + s * h), name).translation for s in range(-2, 3)}
            acc_h = (p[1] - 2 * p[0] + p[-1]) / h**2
            acc_2h = (p[2] - 2 * p[0] + p[-2]) / (2 * h) ** 2
            assert np.abs(acc_h - acc_2h).max() < 3e-6
            R = robot.sensor_placement(q_of(t), name).rotation
            assert f[k] == pytest.approx(R.T @ (acc_h - g), abs=1e-5), name
            largest_dynamic = max(largest_dynamic, float(np.linalg.norm(acc_h)))
    assert largest_dynamic > 0.1


def test_specific_force_at_rest_is_minus_gravity_in_the_sensor_frame(any_robot: SeaRobot) -> None:
    rng = np.random.default_rng(8)
    q = random_q(any_robot, rng)
    z = np.zeros(any_robot.n)
    f = model_specific_force(any_robot, q, z, z)
    for k, name in enumerate(any_robot.sensor_names):
        R = any_robot.sensor_placement(q, name).rotation
        assert R @ f[k] == pytest.approx([0.0, 0.0, 9.81], abs=1e-12)


@pytest.mark.parametrize(
    ("name", "sensor", "joint", "axis"),
    [
        ("arm3", "acc_link3", "elbow", (0.0, math.cos(math.pi / 6), math.sin(math.pi / 6))),
        ("tilt3", "acc_link3", "elbow", (0.0, 0.6, 0.8)),
        ("tilt3", "acc_link1", "base_yaw", (0.0, 1.0, 0.0)),
    ],
)
def test_dh_mount_on_a_tilted_axis(
    name: str, sensor: str, joint: str, axis: tuple[float, ...], request: pytest.FixtureRequest
) -> None:
    """The DH form is relative to the joint-axis frame: d_S along the axis, r_S from it, and the
    sensor's z axis makes the angle alpha_S with the axis, whatever x axis that frame has (the
    axis written in the URDF, in the joint's frame)."""
    robot = request.getfixturevalue(name)
    m = robot.config.accelerometers[robot.sensor_names.index(sensor)].mount
    assert isinstance(m, DhMount)
    q = np.zeros(3)
    T = joint_frame(robot, q, joint).actInv(robot.sensor_placement(q, sensor))
    axis = np.array(axis)
    p = T.translation
    assert p @ axis == pytest.approx(m.d_S, abs=1e-12)
    assert np.linalg.norm(p - (p @ axis) * axis) == pytest.approx(abs(m.r_S), abs=1e-12)
    assert T.rotation[:, 2] @ axis == pytest.approx(math.cos(m.alpha_S), abs=1e-12)


# --------------------------------------------------------------------- the bundled robots
def test_arm3_has_an_unaligned_elbow_at_30_degrees_from_the_shoulder(arm3: SeaRobot) -> None:
    assert arm3.joint_names == ("base_yaw", "shoulder", "elbow")
    assert arm3.model.joints[3].shortname() == "JointModelRevoluteUnaligned"
    q = np.zeros(3)
    shoulder = joint_frame(arm3, q, "shoulder").rotation @ [0.0, 1.0, 0.0]
    elbow = joint_frame(arm3, q, "elbow").rotation @ np.array(arm3.model.joints[3].extract().axis)
    assert math.degrees(math.acos(shoulder @ elbow)) == pytest.approx(30.0, abs=1e-9)
    masses = [arm3.model.inertias[j].mass for j in range(1, 4)]
    assert all(1.0 <= m <= 4.0 for m in masses)
    assert np.all((arm3.K >= 300) & (arm3.K <= 2000))
    assert np.all((arm3.J_m >= 0.05) & (arm3.J_m <= 0.5))
    assert all(np.linalg.norm(a.bias) > 0 for a in arm3.config.accelerometers)


def test_arm3_highest_elastic_mode_and_substeps(arm3: SeaRobot) -> None:
    w = omega_max(arm3, np.zeros(3))
    assert w == pytest.approx(204.4, abs=0.05)  # the figure written in arm3.yaml
    assert w * arm3.config.Ts / arm3.config.sim.substeps <= 0.05


def test_tilt3_has_a_rotation_in_every_joint_origin_and_a_tilted_elbow(tilt3: SeaRobot) -> None:
    """What tilt3 is for (docs/robots.md): every joint origin's rotation turns the joint's axis
    (it is not a mere offset of q), the base axis is written as y, the elbow's is not a
    coordinate axis (RevoluteUnaligned), a sensor 1-2 cm from the base axis, URDF- and
    DH-form mounts, biases, a torque sensor and a plate."""
    assert tilt3.joint_names == ("base_yaw", "shoulder", "elbow")
    kinds = [tilt3.model.joints[j].shortname() for j in range(1, 4)]
    assert kinds == ["JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"]
    elbow_axis = np.array(tilt3.model.joints[3].extract().axis)
    assert np.max(np.abs(elbow_axis)) < 0.9  # not a coordinate axis
    for j, a in enumerate([np.eye(3)[1], np.eye(3)[2], elbow_axis], start=1):
        R = tilt3.model.jointPlacements[j].rotation
        assert np.linalg.norm(R @ a - a) > 0.3, (j, R)  # the origin turns the joint's axis
    q = np.zeros(3)
    world_z = np.array([0.0, 0.0, 1.0])
    base_axis = joint_frame(tilt3, q, "base_yaw").rotation @ [0.0, 1.0, 0.0]
    assert base_axis == pytest.approx(world_z, abs=1e-12)  # a vertical yaw axis written as y
    shoulder = joint_frame(tilt3, q, "shoulder").rotation @ [0.0, 0.0, 1.0]
    assert abs(shoulder @ world_z) < 1e-12  # horizontal
    elbow = joint_frame(tilt3, q, "elbow").rotation @ elbow_axis
    assert math.degrees(math.acos(shoulder @ elbow)) == pytest.approx(22.66, abs=0.01)
    g = SensorGeometry.from_robot(tilt3)
    u, p0 = g.axis[0], g.p0[0]
    assert 0.01 <= np.linalg.norm(p0 - u * (u @ p0)) <= 0.02  # acc_link1 near the base axis
    forms = [type(a.mount) for a in tilt3.config.accelerometers]
    assert DhMount in forms and XyzRpyMount in forms
    assert all(np.linalg.norm(a.bias) > 0 for a in tilt3.config.accelerometers)
    assert tilt3.config.joints[2].torque_sensor is not None and tilt3.config.contacts


def test_tilt3_highest_elastic_mode_and_substeps(tilt3: SeaRobot) -> None:
    w = omega_max(tilt3, np.zeros(3))
    assert w == pytest.approx(224.1, abs=0.05)  # the figures written in tilt3.yaml
    K = np.diag(tilt3.K)
    lam = scipy.linalg.eigh(
        np.block([[K, -K], [-K, K]]),
        scipy.linalg.block_diag(tilt3.mass_matrix(np.zeros(3)), np.diag(tilt3.J_m)),
        eigvals_only=True,
    )
    assert np.sqrt(np.sort(lam)[3:]) == pytest.approx([83.7, 87.1, 224.1], abs=0.05)
    assert np.abs(lam[:3]).max() < 1e-6  # the three rigid modes
    assert w * tilt3.config.Ts / tilt3.config.sim.substeps == pytest.approx(0.045, abs=5e-4)
    assert w * tilt3.config.Ts / 9 == pytest.approx(0.0498, abs=5e-5)  # the header's "9 would give"


def test_panda_highest_elastic_mode_at_ready(panda: SeaRobot) -> None:
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    w = omega_max(panda, READY)
    assert w == pytest.approx(221.1, abs=0.05)  # the figure written in panda.yaml
    assert w <= 250.0
    assert panda.config.Ts == 0.002 and panda.config.sim.substeps == 4


UR5_HOME = np.array([0.0, -1.2, 1.2, -1.5708, -1.5708, 0.0])
Z1_HOME = np.array([0.0, 2.0, -1.5, 1.0708, 0.0, 0.0])


@pytest.mark.parametrize(
    ("name", "home", "w_max", "substeps", "joint", "gap"),
    [
        ("ur5", UR5_HOME, 222.25, 9, "shoulder_lift_joint", 0.030),
        ("z1", Z1_HOME, 259.37, 12, "joint2", 0.020),
    ],
)
def test_real_arm_highest_elastic_mode_and_table(
    name: str, home: np.ndarray, w_max: float, substeps: int, joint: str, gap: float
) -> None:
    """The UR5 and the Z1 of example-robot-data: the figures written in their YAML headers
    (ω_max at home, substeps from ω_max·Ts ≤ 0.05), and a table the force joint reaches:
    the contact point 3 cm above it at home, the joint that presses it is the one that
    carries the reference torque sensor."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    assert robot.config.home == pytest.approx(home.tolist())
    w = omega_max(robot, home)
    assert w == pytest.approx(w_max, abs=0.01)
    assert robot.config.sim.substeps == substeps
    assert w * robot.config.Ts / substeps <= 0.05
    c = robot.config.contacts[0]
    p = robot.frame_placement(home, robot.contact_frame_ids[0]).translation
    height = np.array(c.plate.normal) @ (p - np.array(c.plate.position))
    assert height == pytest.approx(gap, abs=1e-3)
    j, q_touch = contact_angle(robot, 0, home)
    assert robot.joint_names[j] == joint
    assert abs(q_touch - home[j]) < 0.2  # reached well inside the joint's range
    assert [jc.name for jc in robot.config.joints if jc.torque_sensor is not None] == [joint]
    assert all(np.linalg.norm(a.bias) > 0 for a in robot.config.accelerometers)
    assert len(robot.sensor_names) == robot.n
    # the link encoder resolves the spring torque to 0.1 % of the torque limit (docs/robots.md)
    bits = np.array([jc.link_encoder_bits for jc in robot.config.joints])
    limit = np.array([jc.torque_limit for jc in robot.config.joints])
    assert np.all(robot.K * 2 * math.pi / 2.0**bits <= 1e-3 * limit)


def test_z1_gripper_is_locked() -> None:
    robot = SeaRobot.from_yaml("z1", calibrated=False)
    assert robot.joint_names == tuple(f"joint{i}" for i in range(1, 7))
    assert robot.config.locked_joints == {"jointGripper": 0.0}


@pytest.mark.parametrize(("name", "lever"), [("arm3", 0.35), ("tilt3", 0.30)])
def test_plate_is_touched_at_elbow_0_4(name: str, lever: float, request) -> None:
    robot = request.getfixturevalue(name)
    plate = robot.config.contacts[0].plate
    x0, nrm = np.array(plate.position), np.array(plate.normal)
    fid = robot.contact_frame_ids[0]

    def penetration(q3: float) -> float:  # > 0 inside the plate (sim/environment.py)
        return float(nrm @ (x0 - robot.frame_placement(np.array([0, 0, q3]), fid).translation))

    assert penetration(0.4) == pytest.approx(0.0, abs=1e-7)
    assert penetration(0.3) < -0.025  # free before
    assert penetration(0.45) == pytest.approx(lever * 0.05, rel=0.01)  # r * dq past contact
    assert np.linalg.norm(nrm) == pytest.approx(1.0, abs=1e-7)


def test_panda_tcp_is_above_the_table_at_ready(panda: SeaRobot) -> None:
    c = panda.config.contacts[0]
    p = panda.frame_placement(READY, panda.contact_frame_ids[0]).translation
    gap = np.array(c.plate.normal) @ (p - np.array(c.plate.position))
    assert gap == pytest.approx(0.037, abs=1e-3)


# --------------------------------------------------------------------- inputs
def test_inputs_are_checked(arm3: SeaRobot) -> None:
    with pytest.raises(InputError, match=r"shape \(3,\).*got shape \(2,\)"):
        arm3.mass_matrix([0.0, 0.0])
    with pytest.raises(InputError, match="non-finite"):
        arm3.gravity_torque([0.0, float("nan"), 0.0])
    with pytest.raises(ValueError, match="dq"):
        arm3.inverse_dynamics(np.zeros(3), np.full(3, np.inf), np.zeros(3))


def test_contact_jacobian_matches_finite_differences() -> None:
    """The contact point's linear Jacobian (world axes) is the derivative of its position."""
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    q = np.array([0.3, -0.4, 0.5])
    J = robot.contact_jacobian(q, 0)
    fid = robot.contact_frame_ids[0]
    eps = 1e-6
    for j in range(robot.n):
        dq = np.zeros(robot.n)
        dq[j] = eps
        fd = (
            robot.frame_placement(q + dq, fid).translation
            - robot.frame_placement(q - dq, fid).translation
        ) / (2 * eps)
        np.testing.assert_allclose(J[:, j], fd, atol=1e-8)


def test_a_link_named_like_its_fixed_joint_carries_sensors_and_contacts(tmp_path: Path) -> None:
    """The Z1's URDF has a fixed joint and its child link both called ``gripperStator``:
    a frame lookup by name alone is ambiguous there (Pinocchio: "several frames match").
    A contact and an accelerometer on such a link sit where the same point on its parent
    puts them."""
    root = Path(__file__).resolve().parents[1]
    urdf = (
        (root / "urdf" / "paper_rig.urdf")
        .read_text()
        .replace(
            "</robot>",
            '<joint name="tip" type="fixed"><parent link="link"/><child link="tip"/>'
            '<origin xyz="0.5 0 0"/></joint><link name="tip"/></robot>',
        )
    )
    data = yaml.safe_load((root / "configs" / "paper_rig.yaml").read_text())
    data["urdf"] = "robot.urdf"
    data.pop("calibration", None)
    data["contacts"][0].update(link="tip", point=[0.0, 0.0, 0.0])
    data["accelerometers"][0]["link"] = "tip"
    data["accelerometers"][0]["mount"] = {"xyz": [-0.2, 0.0, 0.0]}
    (tmp_path / "robot.urdf").write_text(urdf)
    (tmp_path / "robot.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    robot = SeaRobot.from_yaml(tmp_path / "robot.yaml")
    q = np.array([0.3])
    link = robot.frame_placement(q, robot.link_frame_id("link"))
    contact = robot.frame_placement(q, robot.contact_frame_ids[0]).translation
    np.testing.assert_allclose(contact, link.act(np.array([0.5, 0.0, 0.0])), atol=1e-12)
    sensor = robot.sensor_placement(q, "acc").translation
    np.testing.assert_allclose(sensor, link.act(np.array([0.3, 0.0, 0.0])), atol=1e-12)


def test_with_joint_values_replaces_the_named_fields_only() -> None:
    """A variant with new per-joint values: the named field changes, every other field and
    the source robot stay; a name that is not a joint field or a wrong shape is refused."""
    arm = SeaRobot.from_yaml("arm3", calibrated=False)
    K = arm.K * np.array([1.0, 1.09, 1.0])
    variant = arm.with_joint_values(stiffness=K, motor_coulomb=np.zeros(3))
    np.testing.assert_array_equal(variant.K, K)
    np.testing.assert_array_equal(variant.f_c, np.zeros(3))
    np.testing.assert_array_equal(variant.J_m, arm.J_m)
    np.testing.assert_array_equal(variant.C_link, arm.C_link)
    assert arm.K[1] != K[1] and np.all(arm.f_c > 0)
    with pytest.raises(InputError, match="'stifness' is not a joint field"):
        arm.with_joint_values(stifness=K)
    with pytest.raises(InputError, match="must have shape"):
        arm.with_joint_values(stiffness=K[:2])
