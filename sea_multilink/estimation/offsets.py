"""Offset propagation: the motion of every joint's parent frame, from the upstream estimates.

For joint i, with parent body B (moved by the parent joint, or the fixed base) and parent
frame P (joint i's frame at q_i = 0, fixed to B, placement X = ᴮT_P):

    ω_P  = X_Rᵀ ω_B,   ω̇_P = X_Rᵀ ω̇_B                 from the upstream q̂, q̇̂, q̈̂ (Pinocchio)
    a_P  = specific force of P's origin, in P, by one of two modes:

- ``model``: from Pinocchio's forward kinematics on the upstream estimates:
  a_P = X_Rᵀ (a_B,lin + ω_B × v_B,lin + ω̇_B × t + ω_B × (ω_B × t)) - ᵂR_Pᵀ g, as Pinocchio's
  classical acceleration of P's origin (t = X's translation) minus gravity.
- ``measured`` (the paper's Eq. 21): from the accelerometer s on body B, carried rigidly to
  P's origin with the estimated ω_B, ω̇_B:
  a_P = X_Rᵀ [ᴮR_S (f_s - b_s) + ω̇_B × d + ω_B × (ω_B × d)],   d = t - ᴮp_S.
  It needs no model of the upstream joints' accelerations and no gravity direction, and it
  sees what the model does not (base vibration, upstream link flexibility), but it carries
  the upstream sensor's noise, latency and calibration error into joint i. Where B has no
  accelerometer, or its sample is missing this tick, the model mode is used for that joint.

For a fixed base the first joint's offset is exact: ω_P = ω̇_P = 0, a_P = -ᵂR_Pᵀ g.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from sea_multilink.robot import SeaRobot
from sea_multilink.sensors import kernels
from sea_multilink.sensors.accel_model import KinematicTree, SensorGeometry

FloatArray = NDArray[np.float64]

OffsetMode = Literal["measured", "model"]


class OffsetPropagator:
    """Compute (ω_P, ω̇_P, a_P) of every joint's parent frame, each in that frame.

    The recursion is compiled (:func:`sea_multilink.sensors.kernels.offsets`); it is the
    forward pass of Pinocchio's kinematics restricted to what the filters need, and the tests
    check it against Pinocchio's ``forwardKinematics`` and frame accelerations.

    Args:
        robot: the robot (kinematic tree, placements, axes and gravity are read once).
        geometry: accelerometer geometry (for ``measured``: bias and mount on body B).
        mode: ``"measured"`` (Eq. 21) or ``"model"``.
    """

    def __init__(self, robot: SeaRobot, geometry: SensorGeometry, mode: OffsetMode):
        self.robot, self.mode = robot, mode
        n = robot.n
        tree = KinematicTree.from_robot(robot)
        self.parent, self.XR, self.Xt, self.axis, self.g = (
            tree.parent, tree.XR, tree.Xt, tree.axis, tree.g
        )  # fmt: skip
        # measured mode: the first accelerometer on each joint's parent body, if any
        self.upstream_sensor = np.full(n, -1, dtype=np.int64)
        self._R_B_S = np.zeros((n, 3, 3))
        self._lever = np.zeros((n, 3))
        self._bias = np.zeros((n, 3))
        for i in range(n):
            for k in range(len(geometry.joint)):
                if self.parent[i] >= 0 and geometry.joint[k] == self.parent[i]:
                    self.upstream_sensor[i] = k
                    self._R_B_S[i] = geometry.R0[k]
                    self._lever[i] = self.Xt[i] - geometry.p0[k]
                    self._bias[i] = geometry.bias[k]
                    break
        self.w_P = np.zeros((n, 3))
        self.dw_P = np.zeros((n, 3))
        self.a_P = np.zeros((n, 3))
        self._body = np.zeros((3, n, 3))
        self._no_acc = np.zeros((0, 3))
        self.n_measured = 0  # joints whose last offset came from an accelerometer

    def update(
        self, q: FloatArray, dq: FloatArray, ddq: FloatArray, acc: FloatArray | None = None
    ) -> None:
        """Recompute the offsets from joint estimates (n,) and this tick's accelerometer
        readings (n_sensors, 3) [m/s²] (NaN rows: no sample). Results in w_P, dw_P, a_P."""
        self.update_from_states(np.column_stack([q, dq, ddq]), acc)

    @property
    def kernel_args(self) -> tuple[object, ...]:
        """The recursion's arguments but the states and the readings, in the order of
        :func:`sea_multilink.estimation.kernels.bank_tick`'s ``tree`` (the propagator's own
        arrays, only ever updated in place), for compiled callers."""
        return (
            self.parent, self.XR, self.Xt, self.axis, self.g, self.mode == "measured",
            self.upstream_sensor, self._R_B_S, self._lever, self._bias, self.w_P, self.dw_P,
            self.a_P, self._body[0], self._body[1], self._body[2],
        )  # fmt: skip

    def update_from_states(self, x: FloatArray, acc: FloatArray | None) -> None:
        """As :meth:`update`, with the states as the first three columns of x (n, ≥3)."""
        measured = self.mode == "measured" and acc is not None
        self.n_measured = kernels.offsets(
            self.parent, self.XR, self.Xt, self.axis, self.g, x, measured,
            self.upstream_sensor, self._R_B_S, self._lever, self._bias,
            acc if acc is not None else self._no_acc,
            self.w_P, self.dw_P, self.a_P, self._body[0], self._body[1], self._body[2],
        )  # fmt: skip
