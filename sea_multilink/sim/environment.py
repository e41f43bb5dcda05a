"""Environment contacts: unilateral spring plates touched by points of the links.

A plate is the plane through ``position`` with outward unit normal n (world frame). A contact
point p of a link penetrates it by d = n·(position - p). While d > 0 the plate pushes with
the normal force f = max(0, k d + c ḋ) along n (unilateral: it never pulls, even while the
damper would), ḋ = -n·v_p. The generalised force on the link side is Jᵀ f n with J the
point's linear Jacobian in world axes (LOCAL_WORLD_ALIGNED); the paper's τ_ext (Eq. 1, the
torque the link exerts on the environment) is its negative.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


class SpringPlates:
    """All contacts of a robot config, evaluated together."""

    def __init__(self, robot: SeaRobot):
        self.robot = robot
        cfgs = robot.config.contacts
        self.frame_ids = robot.contact_frame_ids
        self.position = np.array([c.plate.position for c in cfgs], dtype=float).reshape(-1, 3)
        normal = np.array([c.plate.normal for c in cfgs], dtype=float).reshape(-1, 3)
        self.normal = normal / np.linalg.norm(normal, axis=1, keepdims=True) if cfgs else normal
        self.stiffness = np.array([c.stiffness for c in cfgs], dtype=float)
        self.damping = np.array([c.damping for c in cfgs], dtype=float)
        self.force = np.zeros(len(cfgs))  # last normal forces [N]

    def __len__(self) -> int:
        return len(self.frame_ids)

    def penetration(self, q: FloatArray) -> FloatArray:
        """Penetration depth d [m] of every contact point at q (negative: clearance)."""
        model, data = self.robot.model, self.robot.data
        pin.framesForwardKinematics(model, data, np.asarray(q, float))
        p = np.array([data.oMf[f].translation for f in self.frame_ids]).reshape(-1, 3)
        return np.einsum("ij,ij->i", self.normal, self.position - p)

    def generalized_force(self, q: FloatArray, dq: FloatArray, out: FloatArray) -> FloatArray:
        """Write the plates' generalised force on the link side [N·m] into ``out``.

        Runs ``forwardKinematics(q, dq)`` and, for points in contact, ``computeFrameJacobian``.
        Updates ``self.force`` with the normal forces [N].
        """
        out[:] = 0.0
        if not self.frame_ids:
            return out
        model, data = self.robot.model, self.robot.data
        pin.forwardKinematics(model, data, q, dq)
        for c, fid in enumerate(self.frame_ids):
            p = pin.updateFramePlacement(model, data, fid).translation
            n = self.normal[c]
            depth = n @ (self.position[c] - p)
            if depth <= 0.0:
                self.force[c] = 0.0
                continue
            v = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
            f = max(0.0, self.stiffness[c] * depth - self.damping[c] * (n @ v))
            self.force[c] = f
            if f > 0.0:
                J = self.robot._frame_jacobian(q, fid, pin.LOCAL_WORLD_ALIGNED)
                out += J[:3].T @ (f * n)
        return out
