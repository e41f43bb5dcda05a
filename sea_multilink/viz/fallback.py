"""What the viewer draws for a link without any ``<visual>``: capsules and an inertia ellipsoid.

Identification-oriented and hand-written URDFs often give only ``<inertial>`` elements. For
each such link the viewer draws

- a capsule from the link's origin (its joint) to the origin of each child link (the child
  joint), or to its centre of mass when it has no child;
- the link's equivalent ellipsoid of inertia at its centre of mass: the uniform-density solid
  ellipsoid with the link's mass and principal moments of inertia (semi-axes a, b, c with
  I_1 = m (b² + c²) / 5 and cyclic, so a² = 5 (I_2 + I_3 - I_1) / (2 m)), its axes along the
  principal axes.

Shapes are expressed in the frame of the Pinocchio joint that carries the link (a link
attached by a fixed or locked joint moves with its parent's joint), so the viewer places them
with ``data.oMi[joint]``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_MIN_SEGMENT = 1e-3  # [m] shorter segments are not drawn
_MIN_RADIUS = 1e-3  # [m] smallest ellipsoid semi-axis drawn (a rod or a point mass)


@dataclass(frozen=True)
class Segment:
    """A capsule's axis, ``start`` to ``end`` [m], in the frame of joint ``joint_id``."""

    link: str
    joint_id: int
    start: FloatArray
    end: FloatArray

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.end - self.start))


@dataclass(frozen=True)
class InertiaEllipsoid:
    """The equivalent ellipsoid of ``link``: centre and principal axes ``placement`` (in the
    frame of joint ``joint_id``) and semi-axes ``radii`` [m] along the placement's x, y, z."""

    link: str
    joint_id: int
    placement: pin.SE3
    radii: FloatArray


def ellipsoid_radii(mass: float, principal_moments: FloatArray) -> FloatArray:
    """Semi-axes [m] of the uniform solid ellipsoid of ``mass`` [kg] whose principal moments
    about its centre are ``principal_moments`` (3,) [kg·m²] (module docstring); a moment sum
    that is not positive (a rod, a point mass) gives the smallest drawn semi-axis, 1 mm."""
    i1, i2, i3 = (float(x) for x in principal_moments)
    sq = 5.0 / (2.0 * mass) * np.array([i2 + i3 - i1, i1 + i3 - i2, i1 + i2 - i3])
    return np.sqrt(np.maximum(sq, _MIN_RADIUS**2))


def _urdf_inertials(root: ET.Element) -> dict[str, tuple[float, pin.SE3, FloatArray]]:
    """{link: (mass [kg], COM frame in the link frame, inertia 3x3 about the COM in that frame)}
    for the links with an ``<inertial>`` of positive mass."""
    out = {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
        if mass_el is None or inertia_el is None:
            continue
        mass = float(mass_el.get("value", "0"))
        if not mass > 0:
            continue
        origin = inertial.find("origin")
        xyz = [
            float(x)
            for x in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()
        ]
        rpy = [
            float(x)
            for x in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()
        ]
        g = {k: float(inertia_el.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        inertia = np.array(
            [
                [g["ixx"], g["ixy"], g["ixz"]],
                [g["ixy"], g["iyy"], g["iyz"]],
                [g["ixz"], g["iyz"], g["izz"]],
            ]
        )
        out[link.get("name", "")] = (
            mass,
            pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz)),
            inertia,
        )
    return out


def fallback_shapes(
    model: pin.Model, urdf_path: Path, links: list[str] | tuple[str, ...]
) -> tuple[list[Segment], list[InertiaEllipsoid]]:
    """The capsule axes and inertia ellipsoids (module docstring) of ``links``, for ``model``
    (the robot's model: locked joints reduced away) built from the URDF at ``urdf_path``.

    Links that are not body frames of ``model`` are skipped."""
    root = ET.fromstring(Path(urdf_path).read_bytes())
    children: dict[str, list[str]] = {}
    for joint in root.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            children.setdefault(parent.get("link", ""), []).append(child.get("link", ""))
    inertials = _urdf_inertials(root)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateFramePlacements(model, data)

    def body(name: str) -> int | None:
        if not model.existFrame(name, pin.FrameType.BODY):
            return None
        return int(model.getFrameId(name, pin.FrameType.BODY))

    segments: list[Segment] = []
    ellipsoids: list[InertiaEllipsoid] = []
    for name in links:
        fid = body(name)
        if fid is None:
            continue
        frame = model.frames[fid]
        jid = int(frame.parentJoint)
        oMj = data.oMi[jid]
        start = frame.placement.translation.copy()  # the link's origin, in the joint frame
        ends = []
        for child_link in children.get(name, []):
            cid = body(child_link)
            if cid is not None:
                ends.append(oMj.actInv(data.oMf[cid]).translation.copy())
        com = None
        if name in inertials:
            mass, link_com, inertia = inertials[name]
            com_frame = frame.placement * link_com  # COM axes, in the joint frame
            com = com_frame.translation.copy()
            moments, axes = np.linalg.eigh(inertia)
            if np.linalg.det(axes) < 0:
                axes[:, 2] *= -1.0
            placement = com_frame * pin.SE3(axes, np.zeros(3))
            ellipsoids.append(
                InertiaEllipsoid(name, jid, placement, ellipsoid_radii(mass, moments))
            )
        if not ends and com is not None:
            ends = [com]  # a leaf link: from its joint to its mass
        for end in ends:
            if np.linalg.norm(end - start) > _MIN_SEGMENT:
                segments.append(Segment(name, jid, start, end))
    return segments, ellipsoids
