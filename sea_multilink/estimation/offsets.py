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
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.estimation.accel_model import SensorGeometry, _cross
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

OffsetMode = Literal["measured", "model"]


class OffsetPropagator:
    """Compute (ω_P, ω̇_P, a_P) of every joint's parent frame, each in that frame.

    Args:
        robot: the robot (its model and data are used for the forward kinematics).
        geometry: accelerometer geometry (for ``measured``: bias and mount on body B).
        mode: ``"measured"`` (Eq. 21) or ``"model"``.
    """

    def __init__(self, robot: SeaRobot, geometry: SensorGeometry, mode: OffsetMode):
        self.robot, self.mode = robot, mode
        model = robot.model
        n = robot.n
        self.parent = [int(model.parents[i + 1]) for i in range(n)]  # model joint ids
        X = [model.jointPlacements[i + 1] for i in range(n)]
        self.XR = np.array([x.rotation for x in X])  # ᴮR_P, (n, 3, 3)
        self.Xt = np.array([x.translation for x in X])  # ᴮp_P, (n, 3)
        self.g = np.array(model.gravity.linear)
        # measured mode: the first accelerometer on each joint's parent body, if any
        self.upstream_sensor = np.full(n, -1)
        self._R_B_S = np.zeros((n, 3, 3))
        self._lever = np.zeros((n, 3))
        self._bias = np.zeros((n, 3))
        for i in range(n):
            for k in range(len(geometry.joint)):
                if self.parent[i] > 0 and geometry.joint[k] + 1 == self.parent[i]:
                    self.upstream_sensor[i] = k
                    self._R_B_S[i] = geometry.R0[k]
                    self._lever[i] = self.Xt[i] - geometry.p0[k]
                    self._bias[i] = geometry.bias[k]
                    break
        self.w_P = np.zeros((n, 3))
        self.dw_P = np.zeros((n, 3))
        self.a_P = np.zeros((n, 3))
        self._wB = np.zeros((n, 3))
        self._dwB = np.zeros((n, 3))
        self._vB = np.zeros((n, 3))
        self._aB = np.zeros((n, 3))
        self._RWB = np.tile(np.eye(3), (n, 1, 1))
        self.n_measured = 0  # joints whose last offset came from an accelerometer

    def update(
        self, q: FloatArray, dq: FloatArray, ddq: FloatArray, acc: FloatArray | None = None
    ) -> None:
        """Recompute the offsets from joint estimates (n,) and this tick's accelerometer
        readings (n_sensors, 3) [m/s²] (NaN rows: no sample). Results in w_P, dw_P, a_P.

        Runs ``forwardKinematics(q, dq, ddq)`` on ``robot.data``.
        """
        model, data = self.robot.model, self.robot.data
        pin.forwardKinematics(model, data, q, dq, ddq)
        wB, dwB, vB, aB, RWB = self._wB, self._dwB, self._vB, self._aB, self._RWB
        for i, b in enumerate(self.parent):
            if b == 0:
                continue  # fixed base: zeros and identity, set once
            v, a = data.v[b], data.a[b]
            wB[i] = v.angular
            vB[i] = v.linear
            dwB[i] = a.angular
            aB[i] = a.linear
            RWB[i] = data.oMi[b].rotation
        XRt = self.XR.transpose(0, 2, 1)
        np.einsum("kab,kb->ka", XRt, wB, out=self.w_P)
        np.einsum("kab,kb->ka", XRt, dwB, out=self.dw_P)
        t = self.Xt
        # classical acceleration of P's origin in B: spatial linear part + ω × v at that point
        v_O = vB + _cross(wB, t)
        a_O = aB + _cross(dwB, t) + _cross(wB, v_O)
        g_B = np.einsum("kba,b->ka", RWB, self.g)  # gravity in B
        f_B = a_O - g_B
        self.n_measured = 0
        if self.mode == "measured" and acc is not None:
            for i, k in enumerate(self.upstream_sensor):
                if k < 0 or not np.isfinite(acc[k]).all():
                    continue
                d = self._lever[i]
                f_B[i] = (
                    self._R_B_S[i] @ (acc[k] - self._bias[i])
                    + np.cross(dwB[i], d)
                    + np.cross(wB[i], np.cross(wB[i], d))
                )
                self.n_measured += 1
        np.einsum("kab,kb->ka", XRt, f_B, out=self.a_P)
