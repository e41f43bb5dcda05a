"""The URDF's visual meshes, found on disk: ``package://`` URIs and relative paths resolved.

A URDF names its meshes as ``package://<pkg>/<path>``, ``file://<abs>``, an absolute path or a
path relative to the URDF file. :func:`resolve_mesh` looks for ``package://<pkg>/<path>``, in
this order, in:

1. each folder of ``ROS_PACKAGE_PATH`` (``<dir>/<pkg>/<path>``, or ``<dir>/<path>`` when the
   folder is the package itself);
2. the installed example-robot-data's ``share`` folder (its URDFs name
   ``package://example-robot-data/robots/...``);
3. the URDF file's parent folders (a package laid out as ``<pkg>/urdf/x.urdf`` beside its
   ``<pkg>/meshes/``);
4. the path without ``package://<pkg>/`` below each of the URDF's parent folders (a
   package whose folder is not named like the package).

:func:`visual_urdf` rewrites the URDF text with every found mesh as an absolute path and
leaves out the ``<visual>`` elements whose mesh cannot be found, each reported as a
:class:`MissingMesh` naming the link, the file name and the folders searched: the viewer then
draws its fallback for that link instead of refusing the whole robot.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from sea_multilink.errors import ConfigError
from sea_multilink.robot.urdf import package_roots

_PACKAGE = "package://"
_FILE = "file://"


@dataclass(frozen=True)
class MissingMesh:
    """A ``<visual>`` mesh of ``link`` that is not on disk (``filename`` as the URDF writes
    it; ``searched``: the folders looked in)."""

    link: str
    filename: str
    searched: tuple[str, ...]

    def __str__(self) -> str:
        where = ", ".join(self.searched[:4]) + (" ..." if len(self.searched) > 4 else "")
        return (
            f"link '{self.link}': mesh '{self.filename}' not found (looked in "
            f"{where or 'no folder'}; add the package's parent folder to ROS_PACKAGE_PATH); "
            "drawing its fallback"
        )


@dataclass(frozen=True)
class VisualUrdf:
    """The URDF text for the viewer's geometry and what was left out of it.

    Attributes:
        text: the URDF with found meshes as absolute paths, missing ones' ``<visual>`` removed.
        missing: the meshes not found, in file order.
        bare_links: links with no ``<visual>`` left (none in the file, or all missing).
    """

    text: str
    missing: tuple[MissingMesh, ...]
    bare_links: tuple[str, ...]


def resolve_mesh(
    filename: str, urdf_path: Path, roots: list[Path] | None = None
) -> tuple[Path | None, tuple[str, ...]]:
    """The file a URDF mesh name points to, or None; and the folders searched.

    Args:
        filename: as written in the URDF (``package://``, ``file://``, absolute or relative).
        urdf_path: the URDF file (relative names are relative to its folder).
        roots: folders for ``package://`` (default :func:`package_roots`).
    """
    urdf_dir = Path(urdf_path).resolve().parent
    if filename.startswith(_FILE):
        filename = filename[len(_FILE) :]
    if filename.startswith(_PACKAGE):
        pkg, _, rel = filename[len(_PACKAGE) :].partition("/")
        roots = package_roots(urdf_path) if roots is None else roots
        for root in roots:
            for candidate in (root / pkg / rel, root / rel if root.name == pkg else None):
                if candidate is not None and candidate.is_file():
                    return candidate.resolve(), tuple(map(str, roots))
        searched = tuple(map(str, roots))
        for parent in [urdf_dir, *urdf_dir.parents][:6]:
            if (parent / rel).is_file():
                return (parent / rel).resolve(), searched
        return None, searched
    p = Path(filename)
    candidate = p if p.is_absolute() else urdf_dir / p
    if candidate.is_file():
        return candidate.resolve(), (str(urdf_dir),)
    return None, (str(candidate.parent),)


def visual_urdf(urdf_path: Path) -> VisualUrdf:
    """The URDF at ``urdf_path`` with its visual meshes resolved (see :class:`VisualUrdf`).

    Only ``<robot>``'s own ``<link>`` children are links (a ``<gazebo>`` or ``<transmission>``
    block may hold elements of the same names).

    Raises:
        ConfigError: the file cannot be read or is not XML.
    """
    try:
        root = ET.fromstring(Path(urdf_path).read_bytes())
    except (OSError, ET.ParseError) as e:
        raise ConfigError(f"cannot read the URDF for its visuals: {e}", file=urdf_path) from None
    roots = package_roots(urdf_path)
    missing: list[MissingMesh] = []
    bare: list[str] = []
    for link in root.findall("link"):
        name = link.get("name", "")
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            found, searched = resolve_mesh(filename, urdf_path, roots)
            if found is None:
                missing.append(MissingMesh(name, filename, searched))
                link.remove(visual)
            else:
                mesh.set("filename", str(found))
        if link.find("visual") is None:
            bare.append(name)
    return VisualUrdf(ET.tostring(root, encoding="unicode"), tuple(missing), tuple(bare))
