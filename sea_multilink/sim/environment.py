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

from sea_multilink.robot import SeaRobot, frame_jacobian

FloatArray = NDArray[np.float64]


class SpringPlates:
    """All contacts of a robot config, evaluated together."""

    def __init__(self, robot: SeaRobot):
        self.robot = robot
        self._data = robot.new_data()
        cfgs = robot.config.contacts
        self.frame_ids = robot.contact_frame_ids
        self.position = np.array([c.plate.position for c in cfgs], dtype=float).reshape(-1, 3)
        normal = np.array([c.plate.normal for c in cfgs], dtype=float).reshape(-1, 3)
        self.normal = normal / np.linalg.norm(normal, axis=1, keepdims=True) if cfgs else normal
        self.stiffness = np.array([c.stiffness for c in cfgs], dtype=float)
        self.damping = np.array([c.damping for c in cfgs], dtype=float)
        self.force = np.zeros(len(cfgs))  # last normal forces [N]
        # plain-float copies for the per-step arithmetic
        self._normal_rows = [tuple(map(float, n)) for n in self.normal]
        self._position_rows = [tuple(map(float, p)) for p in self.position]
        self._k = [float(k) for k in self.stiffness]
        self._c = [float(c) for c in self.damping]

    def __len__(self) -> int:
        return len(self.frame_ids)

    def penetration(self, q: FloatArray) -> FloatArray:
        """Penetration depth d [m] of every contact point at q (negative: clearance)."""
        model, data = self.robot.model, self._data
        pin.framesForwardKinematics(model, data, np.asarray(q, float))
        p = np.array([data.oMf[f].translation for f in self.frame_ids]).reshape(-1, 3)
        return np.einsum("ij,ij->i", self.normal, self.position - p)

    def generalized_force(self, q: FloatArray, dq: FloatArray, out: FloatArray) -> FloatArray:
        """Write the plates' generalised force on the link side [N·m] into ``out``.

        Runs position-only ``forwardKinematics(q)``, and for points in contact
        ``forwardKinematics(q, dq)`` and ``computeFrameJacobian``. Updates ``self.force`` with
        the normal forces [N]. (Scalar arithmetic on 3-vectors: numpy's per-call overhead
        would cost more than the kinematics here.)
        """
        out[:] = 0.0
        if not self.frame_ids:
            return out
        model, data = self.robot.model, self._data
        pin.forwardKinematics(model, data, q)
        with_velocity = False
        for c, fid in enumerate(self.frame_ids):
            px, py, pz = pin.updateFramePlacement(model, data, fid).translation
            nx, ny, nz = self._normal_rows[c]
            ox, oy, oz = self._position_rows[c]
            depth = nx * (ox - px) + ny * (oy - py) + nz * (oz - pz)
            if depth <= 0.0:
                self.force[c] = 0.0
                continue
            if not with_velocity:
                pin.forwardKinematics(model, data, q, dq)
                with_velocity = True
            v = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
            f = max(0.0, self._k[c] * depth - self._c[c] * (nx * v[0] + ny * v[1] + nz * v[2]))
            self.force[c] = f
            if f > 0.0:
                J = frame_jacobian(model, data, q, fid)
                out += J[:3].T @ (f * self.normal[c])
        return out
