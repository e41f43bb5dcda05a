"""Loading a URDF for an SEA robot: finding it, parsing and checking its joints, links and
inertias, continuous joints as unbounded revolute ones, the locked joints reduced away
(Pinocchio's ``buildReducedModel``)."""

from __future__ import annotations

import importlib.metadata
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.config import (
    EXAMPLE_ROBOT_DATA_PREFIX,
    RobotConfig,
)
from sea_multilink.errors import ConfigError, ModelError

FloatArray = NDArray[np.float64]


MOVABLE_JOINT_TYPES = {"revolute", "continuous", "prismatic", "floating", "planar"}
_UNBOUNDED = 1e9  # [rad] position limit given to continuous joints loaded as revolute


def example_robot_data_share() -> Path | None:
    """The ``share`` folder of the installed example-robot-data (None if not installed)."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        return None
    for f in files:
        parts = Path(str(f)).parts
        if "example-robot-data" in parts and parts[parts.index("example-robot-data") - 1] == (
            "share"
        ):
            located = Path(str(f.locate()))
            k = len(parts) - parts.index("example-robot-data")
            return located.parents[k - 1]
    return None


def package_roots(urdf_path: Path) -> list[Path]:
    """Folders in which ``package://<pkg>/...`` is looked for, in order: each folder of
    ``ROS_PACKAGE_PATH``, the installed example-robot-data's ``share`` folder (its URDFs name
    ``package://example-robot-data/robots/...``), the URDF file's parent folders (the viewer's
    meshes, :mod:`sea_multilink.viz.urdf_meshes`; the collision geometry,
    :mod:`sea_multilink.motion.collisions`)."""
    roots = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    share = example_robot_data_share()
    if share is not None:
        roots.append(share)
    roots += list(Path(urdf_path).resolve().parents)[:6]
    out: list[Path] = []
    for r in roots:
        if r not in out:
            out.append(r)
    return out


def resolve_urdf(cfg: RobotConfig) -> Path:
    """The URDF file a config points to (relative to the YAML, or inside example-robot-data)."""
    if cfg.urdf.startswith(EXAMPLE_ROBOT_DATA_PREFIX):
        return example_robot_data_urdf(cfg.urdf, cfg.path)
    return cfg.resolve(cfg.urdf)


def example_robot_data_urdf(urdf: str, yaml_file: Path | None = None) -> Path:
    """The file of ``example-robot-data:<robot>_description/urdf/<file>.urdf`` in the installed
    example-robot-data package (never the network)."""
    rel = urdf[len(EXAMPLE_ROBOT_DATA_PREFIX) :].lstrip("/")
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError(
            "the URDF is taken from example-robot-data, which is not installed "
            "(pip install example-robot-data)",
            file=yaml_file,
            key="urdf",
        ) from None
    suffix = "example-robot-data/robots/" + rel
    for f in files:
        if str(f).replace("\\", "/").endswith(suffix):
            return Path(str(f.locate()))
    raise ConfigError(
        f"'{rel}' is not in the installed example-robot-data (looked for .../{suffix})",
        file=yaml_file,
        key="urdf",
    )


@dataclass(frozen=True)
class UrdfJoint:
    """A joint as written in the URDF; ``mimic``: the joint its ``<mimic>`` follows, or None."""

    name: str
    type: str
    parent: str
    child: str
    mimic: str | None = None


def parse_urdf(
    path: Path, cfg: RobotConfig | None = None
) -> tuple[ET.ElementTree[ET.Element], dict[str, UrdfJoint], list[str]]:
    yaml_file = cfg.path if cfg is not None else None
    written = f"urdf: '{cfg.urdf}'" if cfg is not None else "the URDF path"
    allowed = (
        "give an existing URDF file, absolute or relative to the YAML file's directory, or "
        f"'{EXAMPLE_ROBOT_DATA_PREFIX}<robot>_description/urdf/<file>.urdf'"
    )
    try:
        # Bytes, not text: the XML parser honours the encoding declaration and reports bad
        # bytes as a ParseError with a line and column (read_text would raise UnicodeError).
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(
            f"URDF file not found: {written} resolves to {path}; {allowed}",
            file=yaml_file,
            key="urdf",
        ) from None
    except OSError as e:
        raise ConfigError(
            f"cannot read the URDF: {written} resolves to {path} ({e.strerror}); {allowed}",
            file=yaml_file,
            key="urdf",
        ) from None
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as e:
        raise ConfigError(
            f"malformed URDF (XML parser: {e}); a URDF must be well-formed XML with a <robot> "
            "root element",
            file=path,
        ) from None
    if root.tag != "robot":
        raise ConfigError(f"malformed URDF: root element is <{root.tag}>, not <robot>", file=path)
    joints: dict[str, UrdfJoint] = {}
    # Only <robot>'s own children: <transmission> and <gazebo> blocks hold <joint> elements too.
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise ConfigError(
                f"malformed URDF: joint '{j.get('name')}' lacks <parent> or <child>", file=path
            )
        name = j.get("name", "")
        jtype = j.get("type", "")
        if jtype in ("revolute", "continuous", "prismatic"):
            _check_axis(j, name, path)
        mimic = j.find("mimic")
        joints[name] = UrdfJoint(
            name, jtype, parent.get("link", ""), child.get("link", ""),
            mimic.get("joint") if mimic is not None else None,
        )  # fmt: skip
    links = [link.get("name", "") for link in root.findall("link")]
    return ET.ElementTree(root), joints, links


def _check_axis(joint: ET.Element, name: str, path: Path) -> None:
    """A 1-DOF joint's ``<axis xyz>`` (default 1 0 0) must be three finite numbers, not all
    zero: Pinocchio normalises it, and a zero axis turns every quantity of the joint into NaN."""
    axis = joint.find("axis")
    raw = axis.get("xyz", "1 0 0") if axis is not None else "1 0 0"
    try:
        xyz = np.array([float(v) for v in raw.split()], dtype=float)
    except ValueError:
        xyz = np.array([np.nan])
    if xyz.shape != (3,) or not np.all(np.isfinite(xyz)) or np.linalg.norm(xyz) < 1e-9:
        raise ModelError(
            f"joint '{name}': <axis xyz=\"{raw}\"> is not a direction; a revolute, continuous "
            "or prismatic joint's axis must be three finite numbers, not all zero (e.g. "
            '"0 0 1")',
            file=path,
        )


def check_urdf_inertials(tree: ET.ElementTree[ET.Element], path: Path) -> None:
    """Refuse masses and inertias Pinocchio would accept silently (mass="abc" becomes 0)."""
    for link in tree.getroot().findall("link"):
        name = link.get("name")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el = inertial.find("mass")
        raw = mass_el.get("value") if mass_el is not None else None
        try:
            mass = float(raw) if raw is not None else float("nan")
        except ValueError:
            mass = float("nan")
        if not math.isfinite(mass) or mass < 0:
            raise ModelError(
                f"link '{name}': mass value {raw!r} is not allowed; it must be a finite "
                "number >= 0 (and > 0 for a link a joint moves)",
                file=path,
            )
        inertia_el = inertial.find("inertia")
        if inertia_el is None or mass == 0:
            continue
        try:
            ixx, ixy, ixz, iyy, iyz, izz = (
                float(inertia_el.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
            )
        except ValueError:
            raise ModelError(
                f"link '{name}': <inertia> has a non-numeric entry {dict(inertia_el.attrib)}",
                file=path,
            ) from None
        check_rotational_inertia(
            np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]),
            f"link '{name}'",
            path,
            point_mass=True,  # a point mass (zero inertia) is a link; its body must not be one
            thin_rod=True,
        )


def check_rotational_inertia(
    inertia: FloatArray,
    what: str,
    path: Path | None,
    *,
    point_mass: bool = False,
    thin_rod: bool = False,
) -> None:
    """Inertia about the COM must be positive definite (or zero, for a point mass when
    ``point_mass``; or with one zero principal moment, a thin rod's about its own axis, when
    ``thin_rod``: I1 = 0, I2 = I3 by the triangle inequality) and satisfy the triangle
    inequality."""
    eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if point_mass and np.all(eig == 0):
        return
    rod = thin_rod and np.all(np.isfinite(eig)) and abs(eig[0]) <= 1e-12 * eig[-1] and eig[1] > 0
    if not rod and (not np.all(np.isfinite(eig)) or eig[0] <= 0):
        raise ModelError(
            f"{what}: rotational inertia about the COM is not positive definite "
            f"(principal moments {eig.tolist()} kg·m²); all must be > 0",
            file=path,
        )
    tol = 1e-9 * eig[-1]
    if eig[0] + eig[1] < eig[2] - tol:
        raise ModelError(
            f"{what}: principal moments {eig.tolist()} kg·m² violate the triangle inequality "
            "I1 + I2 >= I3 (no rigid body has them)",
            file=path,
        )


def as_revolute_urdf(tree: ET.ElementTree[ET.Element]) -> str:
    """URDF text with continuous joints turned into unbounded revolute joints (nq = nv = 1)."""
    root = tree.getroot()
    for j in root.findall("joint"):
        if j.get("type") == "continuous":
            j.set("type", "revolute")
            limit = j.find("limit")
            if limit is None:
                limit = ET.SubElement(j, "limit", {"effort": "0", "velocity": "0"})
            limit.set("lower", str(-_UNBOUNDED))
            limit.set("upper", str(_UNBOUNDED))
    return ET.tostring(root, encoding="unicode")


def build_models(
    tree: ET.ElementTree[ET.Element],
    locked: dict[str, float],
    path: Path,
    gravity: Sequence[float] = (0.0, 0.0, -9.81),
) -> tuple[pin.Model, pin.Model, list[int], FloatArray]:
    """The full Pinocchio model of a parsed URDF and the reduced one with ``locked`` joints
    held at their values; also the locked joint ids and the full configuration used.

    A locked joint named like a link (the SO-100's joint and link 'gripper') makes Pinocchio's
    reduction refuse ("several frames match"): such a joint is renamed in the XML first (it
    disappears from the reduced model anyway).
    """
    links = {link.get("name") for link in tree.getroot().findall("link")}
    renamed = {}
    for j in tree.getroot().findall("joint"):
        name = j.get("name", "")
        if name in locked and name in links:
            renamed[name] = f"{name}__locked"
            j.set("name", renamed[name])
    try:
        full = pin.buildModelFromXML(as_revolute_urdf(tree))
    except (RuntimeError, ValueError) as e:
        raise ConfigError(f"Pinocchio cannot load the URDF: {e}", file=path) from None
    full.gravity = pin.Motion(np.array(gravity, dtype=float), np.zeros(3))
    q_ref = pin.neutral(full)
    lock_ids = []
    for name, value in locked.items():
        jid = full.getJointId(renamed.get(name, name))
        lock_ids.append(jid)
        q_ref[full.joints[jid].idx_q] = value
    reduced = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full
    return full, reduced, lock_ids, q_ref
