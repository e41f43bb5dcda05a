"""The gyroscope model, h(q, q̇, mount, bias), and its Jacobian: the one implementation that
the simulator's sensors, the arm filter and calibration use.

A gyroscope shares its accelerometer's mount (a 6-axis IMU, ``gyro:`` in the accelerometer's
config entry): on body B with orientation R0 in B's frame it reads the body's angular
velocity in the sensor frame plus its bias,

    h_k(x) = R0ᵀ ω_B + b_k,    ω_B = Σ_{j upstream of B, B included} ᴮR_j(q) u_j q̇_j  [rad/s]

(ᴮR_j: joint j's frame expressed in B's). h is linear in q̇, its Jacobian there the joint
axes rotated into the sensor frame; it depends on q only through those rotations (a term in
q̇ too). ω_B comes from the same forward recursion as the accelerometer model
(:func:`sea_multilink.sensors.kernels.offsets`), the Jacobian from the ω part of its
forward-mode differentiation (:func:`sea_multilink.sensors.kernels.tree_angular_velocity`).
Tested against Pinocchio's ``getFrameVelocity(..., LOCAL).angular`` and finite differences
on the Panda and on tilt3 (rotated joint origins), tests/test_gyro_model.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sea_multilink.robot import SeaRobot
from sea_multilink.sensors import kernels
from sea_multilink.sensors.accel_model import SensorGeometry, TreeRecursion

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class GyroGeometry:
    """The gyroscopes: which accelerometer entries carry one, and where.

    Attributes:
        sensor: index in ``robot.sensor_names`` of each gyro's IMU, (m,).
        joint: index of the joint carrying its link directly, (m,).
        R0: sensor orientation in that joint's child frame (the accelerometer's), (m, 3, 3).
        bias: gyro bias [rad/s] in the sensor frame, (m, 3).
    """

    sensor: NDArray[np.int64]
    joint: NDArray[np.int64]
    R0: FloatArray
    bias: FloatArray

    @classmethod
    def from_robot(cls, robot: SeaRobot, bias: FloatArray | None = None) -> GyroGeometry:
        """The gyros of the robot's config, at their accelerometers' (possibly calibrated)
        mounts; ``bias`` overrides the config's gyro biases (m, 3)."""
        accs = robot.config.accelerometers
        sensor = np.array([k for k, a in enumerate(accs) if a.gyro is not None], dtype=np.int64)
        geom = SensorGeometry.on_bodies(robot)
        m = len(sensor)
        b = np.array([accs[k].gyro.bias for k in sensor], float).reshape(m, 3)  # type: ignore[union-attr]
        return cls(
            sensor=sensor,
            joint=geom.joint[sensor].copy(),
            R0=geom.R0[sensor].reshape(m, 3, 3).copy(),
            bias=b if bias is None else np.asarray(bias, float).reshape(m, 3),
        )


class TreeGyroModel:
    """h(x) and ∂h/∂(q, q̇, q̈) of every gyroscope over the whole kinematic tree: what the
    simulator's gyros read (bias included, before their electronics) and what the arm filter
    predicts.

    Args:
        robot: the robot (tree, placements, axes).
        geometry: the gyros (:meth:`GyroGeometry.from_robot`).
    """

    def __init__(self, robot: SeaRobot, geometry: GyroGeometry):
        self.geometry = geometry
        self.recursion = TreeRecursion(robot)
        self.tree = self.recursion.tree
        n, m = robot.n, len(geometry.joint)
        self.n = n
        self.h = np.zeros((m, 3))
        self.H = np.zeros((m, 3, 3, n))

    @property
    def kernel_args(self) -> tuple[object, ...]:
        """What :meth:`evaluate` passes the kernels besides x (the model's own arrays, only
        ever updated in place; h and H last), for compiled callers: the recursion's 15
        (:attr:`~.accel_model.TreeRecursion.kernel_args`), then the gyros' own
        (:func:`sea_multilink.estimation.kernels.gyro_rows`'s ``gyro`` without its row and
        col)."""
        g = self.geometry
        return (*self.recursion.kernel_args, g.joint, g.R0, g.bias, self.h, self.H)

    def evaluate(self, x: FloatArray, jacobian: bool = True) -> tuple[FloatArray, FloatArray]:
        """Predicted readings and (if ``jacobian``) their Jacobian at the joint states x
        (n, ≥2): columns q [rad], q̇ [rad/s] (a q̈ column is ignored).

        Returns (internal buffers, overwritten by the next call):
            h: (n_gyros, 3) [rad/s] in the sensor frames, bias included;
            H: (n_gyros, 3, 3, n): H[k, :, c, j] = ∂h_k/∂x_j,c for c = q, q̇, q̈ (the q̈
            columns are zero; not updated when ``jacobian`` is False).
        """
        rec, tr, g = self.recursion, self.tree, self.geometry
        xx = np.zeros((self.n, 3))
        xx[:, :2] = x[:, :2]
        rec.run(xx)
        kernels.tree_angular_velocity(
            tr.parent, tr.XR, tr.axis, xx, rec.body[0], g.joint, g.R0, g.bias, self.h, self.H,
            jacobian,
        )  # fmt: skip
        return self.h, self.H
