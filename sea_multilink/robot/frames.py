"""Frames on the link side: a sensor's mount placement (both mount forms, Eq. 10-12), the
joint-axis frame, joint axes, and frame Jacobians on a caller's Pinocchio Data."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.config import (
    DhMount,
    XyzRpyMount,
)

FloatArray = NDArray[np.float64]


def mount_placement(mount: DhMount | XyzRpyMount, axis_in_link: FloatArray) -> pin.SE3:
    """Placement of a sensor in its link frame, from either mount form.

    The four-parameter form (Eq. 10-12) is relative to the link's joint-axis frame: the link
    frame rotated so that its z axis is the joint axis (identity when the URDF axis is +z).
    """
    if isinstance(mount, XyzRpyMount):
        return pin.SE3(pin.rpy.rpyToMatrix(*mount.rpy), np.array(mount.xyz, dtype=float))
    t, d, r, a = mount.theta_S, mount.d_S, mount.r_S, mount.alpha_S
    R = pin.utils.rotate("z", t) @ pin.utils.rotate("x", a)  # Eq. 11
    p = np.array([r * math.cos(t), r * math.sin(t), d])  # Eq. 12
    return joint_axis_frame(axis_in_link) * pin.SE3(R, p)


def joint_axis_frame(axis: FloatArray) -> pin.SE3:
    """Rotation taking the link frame to a frame whose z axis is ``axis`` (minimal rotation)."""
    z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    if np.allclose(z, [0.0, 0.0, 1.0]):
        return pin.SE3.Identity()
    if np.allclose(z, [0.0, 0.0, -1.0]):
        return pin.SE3(pin.utils.rotate("x", math.pi), np.zeros(3))
    R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), z).matrix()
    return pin.SE3(R, np.zeros(3))


def frame_jacobian(
    model: pin.Model,
    data: pin.Data,
    q: FloatArray,
    frame_id: int,
    ref: pin.ReferenceFrame = pin.LOCAL_WORLD_ALIGNED,
) -> FloatArray:
    """6 x n Jacobian of a frame (``computeFrameJacobian``: linear rows first), always 2-D
    (eigenpy returns a 1-D array when n = 1). No input checks: for inner loops with their own
    ``data``."""
    J = pin.computeFrameJacobian(model, data, q, frame_id, ref)
    return np.asarray(J).reshape(6, model.nv)


def joint_axis(model: pin.Model, jid: int) -> FloatArray:
    """Unit axis of revolute joint ``jid`` in its own joint frame."""
    S = model.joints[jid].shortname()
    if S.endswith("X"):
        return np.array([1.0, 0.0, 0.0])
    if S.endswith("Y"):
        return np.array([0.0, 1.0, 0.0])
    if S.endswith("Z"):
        return np.array([0.0, 0.0, 1.0])
    axis = np.array(model.joints[jid].extract().axis, dtype=float)  # RevoluteUnaligned
    return axis / np.linalg.norm(axis)
