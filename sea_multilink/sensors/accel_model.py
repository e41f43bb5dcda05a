"""The accelerometer model, h(q, q̇, q̈, mount, bias), and its Jacobians (Eq. 19-21): the one
implementation that the simulator's sensors, the estimators and calibration use.

For joint i with axis u (unit, in its joint frame) and a sensor fixed to the link it moves,
at position p0 and orientation R0 in the joint (child) frame at q = 0, everything is written
in the joint's parent frame P (the joint frame at q = 0, fixed to the parent body):

    p(q)  = R_u(q) p0                                  sensor position            (Eq. 20)
    ω     = ω_P + u q̇                                  link angular velocity
    ω̇     = ω̇_P + u q̈ + (ω_P × u) q̇                    link angular acceleration
    a     = a_P + ω̇ × p + ω × (ω × p)                  specific force at the sensor
    h(x)  = R0ᵀ R_u(q)ᵀ a + b                          in the sensor frame, plus bias

where (ω_P, ω̇_P, a_P) is the offset of the parent frame: its angular velocity and
acceleration, and the specific force (classical acceleration minus gravity) of its origin,
all in P (:mod:`sea_multilink.estimation.offsets`). The paper's Eq. 20 is the case of a DH
chain; the term (ω_P × u) q̇ is the change of direction of a moving joint axis, which Eq. 20
leaves out and which matters as soon as the parent body rotates.

The Jacobian with respect to (q, q̇, q̈) is analytic (tested against finite differences);
the model is evaluated for all sensors of the robot at once (arrays of shape (m, 3)).

Over the whole tree (:class:`TreeAccelModel`: the simulator's sensors and the arm filter) the
offsets come from the same state by the forward kinematics of :class:`KinematicTree`, and
sensor k on body B at p0 with orientation R0 (in B's frame) reads

    h_k(x) = R0ᵀ (f_B + ω̇_B × p0 + ω_B × (ω_B × p0)) + b_k

with ω_B, ω̇_B, f_B (specific force of B's origin) from that recursion; its Jacobian with
respect to every joint's state is forward-mode differentiation of the recursion, compiled
(:func:`sea_multilink.sensors.kernels.tree_specific_force`). Our own code rather than
Pinocchio's ``getFrameAccelerationDerivatives`` for speed: a Python call per sensor costs
more than the whole compiled kernel. Tested against Pinocchio's
``getFrameClassicalAcceleration`` plus gravity rotated into the sensor frame, its kinematic
derivatives and finite differences on URDFs with rotated joint origins
(tests/test_accel_model.py, tests/test_arm_filter.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import ConfigError
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors import kernels

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SensorGeometry:
    """Where each accelerometer sits relative to the joint whose filter uses it.

    Attributes:
        joint: index of that joint in ``robot.joint_names``, (m,).
        axis: the joint axis u in the joint frame, (m, 3).
        p0: sensor position in the joint's child frame [m], (m, 3).
        R0: sensor orientation in the joint's child frame, (m, 3, 3) (R_joint_sensor).
        bias: accelerometer bias [m/s²], (m, 3).
    """

    joint: NDArray[np.int64]
    axis: FloatArray
    p0: FloatArray
    R0: FloatArray
    bias: FloatArray

    @classmethod
    def from_robot(cls, robot: SeaRobot, bias: FloatArray | None = None) -> SensorGeometry:
        """Geometry from the robot's sensor frames, each relative to its configured ``joint``
        (the joint whose filter uses it); ``bias`` overrides the config's (m, 3).

        Raises:
            ConfigError: an accelerometer's ``joint`` is not the one that carries its link
                directly (the per-joint filters need that; :meth:`on_bodies` does not).
        """
        geom = cls.on_bodies(robot, bias)
        for k, j in enumerate(geom.joint):
            if j != robot.sensor_joint_index[k]:
                acc = robot.config.accelerometers[k]
                raise ConfigError(
                    f"accelerometer '{acc.name}' is on link '{acc.link}', which joint "
                    f"'{acc.joint}' moves only through other joints; the estimator needs each "
                    "accelerometer on a link its own joint carries directly",
                    file=robot.config.path,
                    key=f"accelerometers[{k}].joint",
                )
        return geom

    @classmethod
    def on_bodies(cls, robot: SeaRobot, bias: FloatArray | None = None) -> SensorGeometry:
        """Geometry of every sensor relative to the joint that carries its link directly,
        whatever joint the config pairs it with (the whole-tree model needs no pairing);
        ``bias`` overrides the config's (m, 3)."""
        joints, axes, p0s, R0s = [], [], [], []
        for fid in robot.sensor_frame_ids:
            frame = robot.model.frames[fid]
            j = robot.joint_names.index(robot.model.names[frame.parentJoint])
            joints.append(j)
            axes.append(robot.joint_axis(j))
            p0s.append(np.array(frame.placement.translation))
            R0s.append(np.array(frame.placement.rotation))
        m = len(joints)
        b = np.array([a.bias for a in robot.config.accelerometers], float).reshape(m, 3)
        return cls(
            joint=np.array(joints, dtype=np.int64),
            axis=np.array(axes, float).reshape(m, 3),
            p0=np.array(p0s, float).reshape(m, 3),
            R0=np.array(R0s, float).reshape(m, 3, 3),
            bias=b if bias is None else np.asarray(bias, float).reshape(m, 3),
        )


def predict_specific_force(
    geom: SensorGeometry,
    x: FloatArray,
    w_P: FloatArray,
    dw_P: FloatArray,
    a_P: FloatArray,
    jacobian: bool = True,
    out: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray | None]:
    """h(x) and ∂h/∂(q, q̇, q̈) for every sensor (compiled: kernels.specific_force).

    Args:
        geom: the sensors' geometry.
        x: joint states (n, ≥3): columns q [rad], q̇ [rad/s], q̈ [rad/s²].
        w_P, dw_P, a_P: offsets of every joint's parent frame (n, 3): ω_P [rad/s],
            ω̇_P [rad/s²], specific force of its origin [m/s²], all in P.
        jacobian: also return the Jacobian.
        out: preallocated (h, H) to write into (no allocation on the per-tick path).

    Returns:
        h: predicted readings in the sensor frames [m/s²], (m, 3);
        H: (m, 3, 3), H[k, :, c] = ∂h_k/∂x_c for c = q, q̇, q̈ (None if not asked).
    """
    m = len(geom.joint)
    h, H = out if out is not None else (np.empty((m, 3)), np.empty((m, 3, 3)))
    kernels.specific_force(
        geom.joint, geom.axis, geom.p0, geom.R0, geom.bias, np.ascontiguousarray(x[:, :3]),
        w_P, dw_P, a_P, h, H, jacobian,
    )  # fmt: skip
    return h, (H if jacobian else None)


def affine_in_mount(
    joint: int, axis: FloatArray, x: FloatArray, w_P: FloatArray, dw_P: FloatArray, a_P: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The model as an affine function of the mount, per sample, for calibration:
    h = R0ᵀ (A + L p0) + b, A (N, 3) [m/s²], L (N, 3, 3) [1/s²] in the joint's child frame.

    h is affine in p0 (a = a_P + ω̇ × p + ω × (ω × p) with p = R_u p0), so A and L are read off
    the same compiled model as :func:`predict_specific_force` (kernels.specific_force, the one
    implementation) at R0 = I, b = 0 and p0 = 0, e_x, e_y, e_z.

    Args:
        joint: index of the sensor's joint. axis: its axis u in the joint frame (3,).
        x: joint states per sample (N, n, ≥3): q [rad], q̇ [rad/s], q̈ [rad/s²].
        w_P, dw_P, a_P: every joint's parent-frame offsets per sample (N, n, 3).
    """
    N = len(x)
    j4 = np.full(4, joint, dtype=np.int64)
    ax4 = np.tile(np.asarray(axis, float), (4, 1))
    p4 = np.vstack([np.zeros(3), np.eye(3)])
    R4 = np.tile(np.eye(3), (4, 1, 1))
    b4 = np.zeros((4, 3))
    h, H = np.empty((4, 3)), np.empty((4, 3, 3))
    A, L = np.empty((N, 3)), np.empty((N, 3, 3))
    for t in range(N):
        kernels.specific_force(
            j4, ax4, p4, R4, b4, np.ascontiguousarray(x[t, :, :3]), w_P[t], dw_P[t], a_P[t],
            h, H, False,
        )  # fmt: skip
        A[t] = h[0]
        L[t] = (h[1:] - h[0]).T
    return A, L


def mount_jacobian(
    A: FloatArray, L: FloatArray, p0: FloatArray, R0: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """h = R0ᵀ (A + L p0) + b and its Jacobians per sample with respect to the mount and bias:
    ∂h/∂p0 = R0ᵀ L (N, 3, 3); ∂h/∂φ = [R0ᵀ (A + L p0)]× (N, 3, 3) for R0 → R0 exp([φ]×)
    (a rotation φ [rad] of the sensor in its own frame); ∂h/∂b = I. Returns (h - b, ∂h/∂p0,
    ∂h/∂φ)."""
    a = A + L @ p0  # (N, 3) in the joint's child frame
    f = a @ R0  # rows: R0ᵀ a
    dp = np.einsum("ji,njk->nik", R0, L)
    S = np.zeros((len(f), 3, 3))
    S[:, 0, 1], S[:, 0, 2] = -f[:, 2], f[:, 1]
    S[:, 1, 0], S[:, 1, 2] = f[:, 2], -f[:, 0]
    S[:, 2, 0], S[:, 2, 1] = -f[:, 1], f[:, 0]
    return f, dp, S


@dataclass(frozen=True)
class KinematicTree:
    """The robot's tree as the compiled recursion reads it (read once from Pinocchio's model).

    Attributes:
        parent: index of each joint's parent body (-1: the fixed base), (n,).
        XR, Xt: placement of joint i's parent frame P in its parent body's frame, ᴮR_P
            (n, 3, 3) and ᴮp_P [m] (n, 3).
        axis: unit joint axes in their joint frames, (n, 3).
        g: gravity in the world frame [m/s²], (3,).
    """

    parent: NDArray[np.int64]
    XR: FloatArray
    Xt: FloatArray
    axis: FloatArray
    g: FloatArray

    @classmethod
    def from_robot(cls, robot: SeaRobot) -> KinematicTree:
        model, n = robot.model, robot.n
        X = [model.jointPlacements[i + 1] for i in range(n)]
        return cls(
            parent=np.array([model.parents[i + 1] - 1 for i in range(n)], dtype=np.int64),
            XR=np.array([x.rotation for x in X], dtype=float).reshape(n, 3, 3),
            Xt=np.array([x.translation for x in X], dtype=float).reshape(n, 3),
            axis=np.array([robot.joint_axis(i) for i in range(n)], dtype=float).reshape(n, 3),
            g=np.array(model.gravity.linear, dtype=float),
        )


class TreeRecursion:
    """The whole-tree kinematic recursion in model mode (:func:`~.kernels.offsets` from the
    joint states alone) with its scratch: every body's ω, ω̇ and origin specific force, in
    place. The one recursion that :class:`TreeAccelModel` and the gyro model
    (:class:`~.gyro_model.TreeGyroModel`) evaluate their sensors on.

    Args:
        robot: the robot (tree, placements, axes, gravity).
    """

    def __init__(self, robot: SeaRobot):
        self.tree = KinematicTree.from_robot(robot)
        n = robot.n
        self.w_P, self.dw_P, self.a_P = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        self.body = np.zeros((3, n, 3))  # ω, ω̇, origin specific force of each body
        # the recursion's inputs for measured offsets, unused here (model mode)
        self._none_i, self._none_33 = np.full(n, -1, dtype=np.int64), np.zeros((n, 3, 3))
        self._none_3, self._no_acc = np.zeros((n, 3)), np.zeros((0, 3))

    @property
    def kernel_args(self) -> tuple[object, ...]:
        """The recursion's 15 arguments besides x, as compiled callers pass them: (parent, XR,
        Xt, axis, g, none_i, none_33, none_3, no_acc, w_P, dw_P, a_P, body ω, ω̇, f)."""
        tr, body = self.tree, self.body
        return (
            tr.parent, tr.XR, tr.Xt, tr.axis, tr.g, self._none_i, self._none_33, self._none_3,
            self._no_acc, self.w_P, self.dw_P, self.a_P, body[0], body[1], body[2],
        )  # fmt: skip

    def run(self, x: FloatArray) -> None:
        """The recursion at the joint states x (n, 3) [rad, rad/s, rad/s²], into the scratch."""
        tr, body = self.tree, self.body
        kernels.offsets(
            tr.parent, tr.XR, tr.Xt, tr.axis, tr.g, x, False, self._none_i, self._none_33,
            self._none_3, self._none_3, self._no_acc, self.w_P, self.dw_P, self.a_P,
            body[0], body[1], body[2],
        )  # fmt: skip


class TreeAccelModel:
    """h(x) and ∂h/∂(q, q̇, q̈) of every accelerometer over the whole kinematic tree: what the
    simulator's sensors read (bias included, before their electronics) and what the arm filter
    predicts.

    Args:
        robot: the robot (tree, placements, axes, gravity).
        geometry: the sensors' geometry and biases, each relative to the joint carrying its
            link (:meth:`SensorGeometry.on_bodies`; :meth:`SensorGeometry.from_robot` gives the
            same where the config pairs each sensor with that joint).
    """

    def __init__(self, robot: SeaRobot, geometry: SensorGeometry):
        self.geometry = geometry
        self.recursion = TreeRecursion(robot)
        self.tree = self.recursion.tree
        n, m = robot.n, len(geometry.joint)
        self.n = n
        self.h = np.zeros((m, 3))
        self.H = np.zeros((m, 3, 3, n))

    @property
    def kernel_args(self) -> tuple[object, ...]:
        """What :meth:`evaluate` passes the kernels besides x, in the order of
        :func:`sea_multilink.estimation.kernels.arm_tick`'s ``model`` (the model's own arrays,
        only ever updated in place; h and H last), for compiled callers: the recursion's 15
        (:attr:`TreeRecursion.kernel_args`), then the sensors'."""
        g = self.geometry
        return (*self.recursion.kernel_args, g.joint, g.p0, g.R0, g.bias, self.h, self.H)

    def evaluate(self, x: FloatArray, jacobian: bool = True) -> tuple[FloatArray, FloatArray]:
        """Predicted readings and (if ``jacobian``) their Jacobian at the joint states x
        (n, ≥3): columns q [rad], q̇ [rad/s], q̈ [rad/s²].

        Returns (internal buffers, overwritten by the next call):
            h: (n_sensors, 3) [m/s²] in the sensor frames, bias included;
            H: (n_sensors, 3, 3, n): H[k, :, c, j] = ∂h_k/∂x_j,c for c = q, q̇, q̈ (not
            updated when ``jacobian`` is False).
        """
        rec, tr, g = self.recursion, self.tree, self.geometry
        x = np.ascontiguousarray(x[:, :3])
        rec.run(x)
        body = rec.body
        kernels.tree_specific_force(
            tr.parent, tr.XR, tr.Xt, tr.axis, x, body[0], body[1], body[2], rec.w_P,
            g.joint, g.p0, g.R0, g.bias, self.h, self.H, jacobian,
        )  # fmt: skip
        return self.h, self.H
