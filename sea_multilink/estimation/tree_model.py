"""Every accelerometer as a function of every joint's state: the whole-tree measurement model.

The arm filter (:mod:`sea_multilink.estimation.arm_ekf`) observes all sensors with one state
(q, q̇, q̈ of every joint), so each sensor's prediction is the accelerometer model of
:mod:`sea_multilink.estimation.accel_model` with the offsets of its joint taken from the same
state (``offset: model``, :mod:`sea_multilink.estimation.offsets`): the forward kinematics of
the whole tree. For sensor k on body B at p0 with orientation R0 (in B's frame):

    h_k(x) = R0ᵀ (f_B + ω̇_B × p0 + ω_B × (ω_B × p0)) + b_k                     (Eq. 19-20)

with ω_B, ω̇_B, f_B (specific force of B's origin) from the offsets recursion. H = ∂h/∂x is
analytic: forward-mode differentiation of that recursion, written out in a compiled kernel
(:func:`sea_multilink.estimation.kernels.tree_specific_force`). Our own code rather than
Pinocchio's ``getFrameAccelerationDerivatives`` for speed: a Python call per sensor costs
more than the whole compiled kernel. Tested against Pinocchio's kinematic derivatives and
finite differences on URDFs with rotated joint origins, and its value against
:meth:`SeaRobot.specific_force` (tests/test_tree_model.py).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sea_multilink.estimation import kernels
from sea_multilink.estimation.accel_model import SensorGeometry
from sea_multilink.estimation.offsets import OffsetPropagator
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


class TreeAccelModel:
    """h(x) and ∂h/∂(q, q̇, q̈) of every accelerometer over the whole kinematic tree.

    Args:
        robot: the robot (tree, placements, axes, gravity).
        geometry: the sensors' geometry and biases (:class:`SensorGeometry`).
    """

    def __init__(self, robot: SeaRobot, geometry: SensorGeometry):
        self.geometry = geometry
        self.offsets = OffsetPropagator(robot, geometry, "model")
        self.n = robot.n
        m = len(geometry.joint)
        self.h = np.zeros((m, 3))
        self.H = np.zeros((m, 3, 3, self.n))

    def evaluate(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Predicted readings and their Jacobian at the joint states x (n, ≥3): columns q [rad],
        q̇ [rad/s], q̈ [rad/s²].

        Returns (internal buffers, overwritten by the next call):
            h: (n_sensors, 3) [m/s²] in the sensor frames, bias included;
            H: (n_sensors, 3, 3, n): H[k, :, c, j] = ∂h_k/∂x_j,c for c = q, q̇, q̈.
        """
        off, g = self.offsets, self.geometry
        x = np.ascontiguousarray(x[:, :3])
        off.update_from_states(x, None)
        body = off._body
        kernels.tree_specific_force(
            off.parent, off.XR, off.Xt, off.axis, x, body[0], body[1], body[2], off.w_P,
            g.joint, g.p0, g.R0, g.bias, self.h, self.H,
        )  # fmt: skip
        return self.h, self.H
