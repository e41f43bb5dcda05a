"""The robot in meshcat: replay a log as an animation, or follow a simulation live.

What is drawn (paths under ``/meshcat``):

- ``<robot>/visuals/<geometry>``: the URDF's visual geometry through Pinocchio's
  ``MeshcatVisualizer`` (meshes where the URDF has them, simple shapes otherwise);
- ``sea/accelerometers/<sensor>``: a triad (x red, y green, z blue, 5 cm) at each
  accelerometer frame;
- ``sea/plates/<contact>``: each spring plate as a thin box (20 x 20 x 0.5 cm) whose face lies
  in the plate's plane, through its position, oriented by its normal;
- ``sea/torque/<series>/<joint>``: per joint an arrow along the joint axis for the external
  torque τ_ext (Eq. 1) of each series: ``truth`` or ``ref`` (grey, wide, translucent) and the
  estimators ``de`` (red), ``mob`` (blue), ``rtob`` (green), side by side. The arrow's tip is at
  |τ| / ``torque_scale`` [m] from the joint origin (``torque_scale`` in N·m per m, default
  20 N·m/m: 6 N·m is a 30 cm arrow), pointing along +axis for τ > 0 (right-hand rule).

The meshcat server runs in a subprocess on loopback (127.0.0.1) with explicit ports: a free
port is found by binding a socket to port 0 (unless ``port`` gives the web port), never
meshcat's fixed defaults 6000/7000. A server that does not answer within ``timeout`` raises
:class:`ViewerError` (never a hang); the subprocess is terminated by :meth:`SeaViewer.close`
(context manager, and at interpreter exit), and exits by itself within 0.5 s of its parent's
death (a viewer killed by a signal leaves no server behind).

Kinematics run on the viewer's own ``pin.Data`` (not ``robot.data``), so a live viewer can be
called from inside a simulation loop without disturbing it.
"""

from __future__ import annotations

import atexit
import contextlib
import math
import socket
import subprocess
import sys
import tempfile
import time
import warnings
import webbrowser
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
import zmq
from meshcat.animation import Animation
from numpy.typing import ArrayLike, NDArray
from pinocchio.visualize import MeshcatVisualizer

from sea_multilink.errors import ConfigError, InputError, SeaError
from sea_multilink.estimation.estimator import EstimateSeries
from sea_multilink.estimation.torque_estimators import TORQUE_ESTIMATORS
from sea_multilink.io_utils import atomic_write_text
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot
from sea_multilink.viz import DEFAULT_FPS, DEFAULT_TIMEOUT, DEFAULT_TORQUE_SCALE
from sea_multilink.viz.fallback import fallback_shapes
from sea_multilink.viz.page_panel import Curve, add_panel, panel_html
from sea_multilink.viz.urdf_meshes import MissingMesh, VisualUrdf, package_roots, visual_urdf

FloatArray = NDArray[np.float64]

#: Estimator series that can be drawn, and their EstimateSeries field (the registry).
METHODS = {e.key: e.field for e in TORQUE_ESTIMATORS}
#: Colours (0xRRGGBB) of the torque arrows per series.
COLORS = {"truth": 0x808080, "ref": 0x808080} | {e.key: e.color_int for e in TORQUE_ESTIMATORS}
#: Legend labels of the estimators (in the saved page's panel).
METHOD_LABELS = {e.key: e.label for e in TORQUE_ESTIMATORS}
_DASHED = {e.key for e in TORQUE_ESTIMATORS if e.dashed}

_TRIAD_SIZE = 0.05  # [m]
_PLATE_SIZE = (0.2, 0.2, 0.005)  # [m] in-plane, in-plane, thickness
_HEAD_LENGTH = 0.03  # [m] arrow head
_SHAFT_RADIUS = 0.006  # [m] estimator arrows; the reference arrow is twice as wide
_SIDE_STEP = 0.025  # [m] lateral spacing between the arrows of one joint
_TINY = 1e-6  # scale used for a zero (or missing) torque: three.js dislikes a zero scale
_Y = np.array([0.0, 1.0, 0.0])
#: Colours (0xRRGGBB) of the fallback drawn for links without visuals.
FALLBACK_COLORS = {"capsule": 0x17BECF, "inertia": 0xB07CC6}
_CAPSULE_RADIUS_RATIO = 0.07  # capsule radius / median capsule length
_CAPSULE_RADIUS = (0.005, 0.03)  # [m] bounds of the capsule radius
_CAMERA_FOV = 75.0  # [deg] meshcat's default camera, vertical
_MIN_ASPECT = 0.8  # narrowest pane (width / height) the framing allows for
_FRAMING_POSES = 40  # at most this many of a replay's frames bound its workspace
_FRAME_MARGIN = 1.15  # the camera this much farther than the closest that frames the box
_VIEW_DIRECTION = np.array([0.7, 1.0, 0.5]) / np.linalg.norm([0.7, 1.0, 0.5])  # target -> camera

# The server: meshcat's own bridge with both ports given, the web server on loopback only.
_SERVER_SCRIPT = """
import os, sys, threading, time
from meshcat.servers.zmqserver import ZMQWebSocketBridge

def exit_with_parent(parent=os.getppid()):  # never outlive the viewer (even if it is killed)
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(0)

threading.Thread(target=exit_with_parent, daemon=True).start()

class Bridge(ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **kw: listen(port, address="127.0.0.1", **kw)
        return app

bridge = Bridge(zmq_url=sys.argv[1], host="127.0.0.1", port=int(sys.argv[2]))
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


class ViewerError(SeaError, RuntimeError):
    """The meshcat server could not be started or stopped answering."""


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port that is free now on ``host`` (bound to port 0, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


# --------------------------------------------------------------------------- server
class MeshcatServer:
    """A meshcat server subprocess on 127.0.0.1 with explicit ports.

    Args:
        port: web (HTTP and websocket) port; None picks a free one.
        zmq_port: ZeroMQ command port; None picks a free one.
        timeout: [s] to wait for the server to report its URLs.
    """

    def __init__(
        self, port: int | None = None, zmq_port: int | None = None, timeout: float = DEFAULT_TIMEOUT
    ):
        if timeout <= 0:
            raise InputError(f"timeout must be > 0 s, got {timeout}")
        self.proc: subprocess.Popen[bytes] | None = None
        auto = port is None and zmq_port is None
        attempts = 3 if auto else 1  # a free port can be taken between the probe and the bind
        for attempt in range(attempts):
            self.web_port = port if port is not None else free_port()
            self.zmq_port = zmq_port if zmq_port is not None else free_port()
            if self.zmq_port == self.web_port:
                self.zmq_port = free_port()
            try:
                self._start(timeout)
                break
            except _ExitedError as e:
                if attempt == attempts - 1:
                    raise ViewerError(
                        f"the meshcat server exited at start (web port {self.web_port}, zmq "
                        f"port {self.zmq_port}; is a port in use? give another: --port N, port=N): "
                        f"{e}"
                    ) from None
        atexit.register(self.close)

    def _start(self, timeout: float) -> None:
        self.zmq_url = f"tcp://127.0.0.1:{self.zmq_port}"
        # stdout+stderr to a file: a pipe left unread could block the server
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 (closed in _stop)
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-c", _SERVER_SCRIPT, self.zmq_url, str(self.web_port)],
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # Ctrl-C in a terminal goes to us, not to the server
        )
        deadline = time.monotonic() + timeout
        while True:
            self._log.seek(0)
            out = self._log.read().decode("utf-8", "replace")
            if "web_url=" in out and out.rstrip("\r").endswith("\n"):
                line = next(x for x in out.splitlines() if x.startswith("web_url="))
                self.web_url = line.split("=", 1)[1].strip()
                return
            if self.proc.poll() is not None:
                self._stop()
                tail = out.strip().splitlines()[-1:] or ["(no output)"]
                raise _ExitedError(f"exit code {self.proc.returncode}: {tail[0]}")
            if time.monotonic() > deadline:
                self._stop()
                raise ViewerError(
                    f"the meshcat server did not start within {timeout} s (web port "
                    f"{self.web_port}, zmq port {self.zmq_port}); output so far: "
                    f"{out.strip()[-300:] or '(none)'}"
                )
            time.sleep(0.02)

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def _stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()

    def close(self) -> None:
        """Terminate the server (idempotent)."""
        if self.proc is not None:
            self._stop()
        atexit.unregister(self.close)


class _ExitedError(Exception):
    """The server subprocess exited before it was ready."""


class _Window:
    """The client side of meshcat's ``ViewerWindow`` with timeouts (a dead server raises)."""

    def __init__(self, server: MeshcatServer, timeout: float):
        self.server = server
        self.zmq_url, self.web_url = server.zmq_url, server.web_url
        self.timeout = timeout
        self.context = zmq.Context()
        self.zmq_socket = self._connect()

    def _connect(self) -> zmq.Socket[bytes]:
        s: zmq.Socket[bytes] = self.context.socket(zmq.REQ)
        ms = int(self.timeout * 1000)
        s.setsockopt(zmq.RCVTIMEO, ms)
        s.setsockopt(zmq.SNDTIMEO, ms)
        s.setsockopt(zmq.LINGER, 0)
        s.connect(self.zmq_url)
        return s

    def _request(self, frames: list[bytes]) -> bytes:
        try:
            self.zmq_socket.send_multipart(frames)
            return bytes(self.zmq_socket.recv())
        except zmq.Again:
            # a REQ socket that missed its reply is stuck: replace it
            self.zmq_socket.close(linger=0)
            self.zmq_socket = self._connect()
            state = "running" if self.server.alive else "not running"
            raise ViewerError(
                f"the meshcat server ({self.zmq_url}, {state}) did not answer within "
                f"{self.timeout} s"
            ) from None

    def send(self, command: Any) -> None:
        data = command.lower()
        self._request([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])

    def get_scene(self) -> str:
        return self._request([b"get_scene"]).decode("utf-8")

    def open(self) -> _Window:
        open_browser(self.web_url)
        return self

    def close(self) -> None:
        self.zmq_socket.close(linger=0)
        self.context.term()


def open_browser(url: str) -> bool:
    """Open ``url`` in a browser where there is one; False (no error) where there is none."""
    try:
        return bool(webbrowser.open(url, new=2))
    except webbrowser.Error:
        return False


# --------------------------------------------------------------------------- geometry
def package_dirs(urdf_path: Path) -> list[str]:
    """Folders in which ``package://<pkg>/...`` URIs are looked up (viz/urdf_meshes.py):
    ROS_PACKAGE_PATH, example-robot-data's ``share`` folder, the URDF's parent folders."""
    return [str(p) for p in package_roots(urdf_path)]


class MissingMeshWarning(UserWarning):
    """A visual mesh of the URDF was not found; the viewer draws the link's fallback."""


def load_visuals(robot: SeaRobot) -> tuple[pin.GeometryModel, VisualUrdf]:
    """The URDF's visual geometry with its mesh paths resolved (viz/urdf_meshes.py), attached
    to ``robot.model``'s joints (locked joints reduced away, see
    :meth:`SeaRobot.geometry_model`), and what was left out: the meshes not found and the
    links without a visual."""
    visuals = visual_urdf(robot.urdf_path)
    try:
        geom = robot.geometry_model(
            pin.GeometryType.VISUAL, package_dirs(robot.urdf_path), urdf_text=visuals.text
        )
    except ConfigError as e:
        raise ViewerError(str(e)) from None
    return geom, visuals


def visual_model(robot: SeaRobot) -> pin.GeometryModel:
    """The visual geometry of :func:`load_visuals` alone."""
    return load_visuals(robot)[0]


class _ShiftedCylinder(mg.Cylinder):  # type: ignore[misc]
    """A cylinder along y whose geometry spans y in [y0, y0 + height] (meshcat centres it)."""

    def __init__(self, height: float, y0: float, **kw: Any):
        super().__init__(height, **kw)
        self._offset = y0 + 0.5 * height

    def intrinsic_transform(self) -> NDArray[np.float64]:
        T = np.eye(4)
        T[1, 3] = self._offset
        return T


def _align_y(axis: FloatArray) -> pin.SE3:
    """Rotation taking +y (meshcat's cylinder axis) to ``axis``."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    if np.allclose(a, -_Y):
        return pin.SE3(pin.utils.rotate("x", math.pi), np.zeros(3))
    return pin.SE3(pin.Quaternion.FromTwoVectors(_Y, a).matrix(), np.zeros(3))


def _plate_transform(position: Sequence[float], normal: Sequence[float]) -> FloatArray:
    """Box centre half a thickness behind the plane, box z along the normal."""
    n = np.asarray(normal, dtype=float)
    n /= np.linalg.norm(n)
    R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), n).matrix()
    if np.allclose(n, [0.0, 0.0, -1.0]):
        R = pin.utils.rotate("x", math.pi)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(position, dtype=float) - 0.5 * _PLATE_SIZE[2] * n
    return T


def _hold(a: FloatArray, before: float = 0.0) -> FloatArray:
    """Each NaN replaced by the last finite value before it in its column (``before``, default
    0, before any)."""
    out = np.array(a, dtype=float)
    for j in range(out.shape[1]):
        col = out[:, j]
        ok = np.isfinite(col)
        idx = np.where(ok, np.arange(len(col)), -1)
        np.maximum.accumulate(idx, out=idx)
        out[:, j] = np.where(idx >= 0, col[np.maximum(idx, 0)], before)
    return out


# --------------------------------------------------------------------------- viewer
class SeaViewer:
    """A robot in a meshcat server of its own (see the module docstring for what is drawn).

    Args:
        robot: the robot.
        port: web port of the server (None: a free one); the zmq port is always a free one.
        open: open the viewer's URL in a browser where there is one.
        torque_scale: [N·m per m] arrow length scale (default 20 N·m/m).
        timeout: [s] for the server to start and for each command.
        background: optional (top, bottom) background colours as 0xRRGGBB.

    Attributes:
        url: the viewer's web URL (``http://127.0.0.1:<port>/static/``).
        port, zmq_port: the ports used.
        vis: the ``meshcat.Visualizer``; viz: Pinocchio's ``MeshcatVisualizer``.
    """

    def __init__(
        self,
        robot: SeaRobot,
        *,
        port: int | None = None,
        open: bool = False,
        torque_scale: float = DEFAULT_TORQUE_SCALE,
        timeout: float = DEFAULT_TIMEOUT,
        background: tuple[int, int] | None = None,
    ):
        if not (math.isfinite(torque_scale) and torque_scale > 0):
            raise InputError(f"torque_scale must be a finite number > 0 N·m/m, got {torque_scale}")
        self.robot = robot
        self.torque_scale = float(torque_scale)
        self.server = MeshcatServer(port=port, timeout=timeout)
        try:
            self._window: _Window | None = _Window(self.server, timeout)
            self.vis = meshcat.Visualizer(window=self._window)
            self.url: str = self.server.web_url
            self.port, self.zmq_port = self.server.web_port, self.server.zmq_port
            self.geom, visuals = load_visuals(robot)
            self.missing_meshes: tuple[MissingMesh, ...] = visuals.missing
            for m in visuals.missing:
                warnings.warn(str(m), MissingMeshWarning, stacklevel=2)
            self.fallback_links: tuple[str, ...] = visuals.bare_links
            self._segments, self._ellipsoids = fallback_shapes(
                robot.model, robot.urdf_path, visuals.bare_links
            )
            self._boxes = [_local_box(g.geometry) for g in self.geom.geometryObjects]
            self.viz = MeshcatVisualizer(robot.model, visual_model=self.geom)
            self.viz.initViewer(viewer=self.vis)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # unsupported geometries: drawn without them
                self.viz.loadViewerModel(rootNodeName=robot.config.name)
            self._series: list[str] = []
            self._panel: tuple[FloatArray, list[Curve]] | None = None
            self._panel_t0 = 0.0
            self._mesh_scale = {
                self.viz.getViewerNodeName(g, pin.GeometryType.VISUAL): np.diag([*g.meshScale, 1])
                for g in self.geom.geometryObjects
            }
            self._load_extras()
            if background is not None:
                self.vis["/Background"].set_property("top_color", _rgb(background[0]))
                self.vis["/Background"].set_property("bottom_color", _rgb(background[1]))
            home = self.home()
            self.display(home)
            self.look_at_robot(home)
        except BaseException:
            self.close()
            raise
        if open:
            open_browser(self.url)

    @property
    def series(self) -> tuple[str, ...]:
        """The torque series drawn so far (``truth``/``ref`` and estimator names)."""
        return tuple(self._series)

    # ----------------------------------------------------------------- scene
    def home(self) -> FloatArray:
        """The config's ``home`` pose [rad] (the neutral pose where it has none)."""
        home = self.robot.config.home
        return np.array(home, dtype=float) if home is not None else pin.neutral(self.robot.model)

    def _load_fallback(self) -> None:
        """Capsules and inertia ellipsoids for the links without visuals (viz/fallback.py)."""
        lengths = [s.length for s in self._segments]
        radius = (
            float(np.clip(_CAPSULE_RADIUS_RATIO * np.median(lengths), *_CAPSULE_RADIUS))
            if lengths
            else 0.0
        )
        self.capsule_radius = radius  # [m]
        capsule = mg.MeshPhongMaterial(color=FALLBACK_COLORS["capsule"])
        ellipsoid = mg.MeshPhongMaterial(
            color=FALLBACK_COLORS["inertia"], transparent=True, opacity=0.45
        )
        for k, seg in enumerate(self._segments):
            node = self.vis[f"sea/fallback/{seg.link}/capsule_{k}"]
            shaft = np.eye(4)
            shaft[1, 3] = 0.5 * seg.length
            node["shaft"].set_object(mg.Cylinder(seg.length, radius), capsule)
            node["shaft"].set_transform(shaft)
            node["start"].set_object(mg.Sphere(radius), capsule)
            end = np.eye(4)
            end[1, 3] = seg.length
            node["end"].set_object(mg.Sphere(radius), capsule)
            node["end"].set_transform(end)
        for e in self._ellipsoids:
            self.vis[f"sea/fallback/{e.link}/inertia"].set_object(
                mg.Ellipsoid(e.radii.tolist()), ellipsoid
            )

    def _load_extras(self) -> None:
        self._load_fallback()
        for name in self.robot.sensor_names:
            self.vis[f"sea/accelerometers/{name}"].set_object(mg.triad(_TRIAD_SIZE))
        for c in self.robot.config.contacts:
            node = self.vis[f"sea/plates/{c.name}"]
            node.set_object(mg.Box(_PLATE_SIZE), mg.MeshPhongMaterial(color=0xC8A040))
            node.set_transform(_plate_transform(c.plate.position, c.plate.normal))

    def _add_series(self, series: str) -> None:
        if series in self._series:
            return
        wide = series in ("truth", "ref")
        r = 2 * _SHAFT_RADIUS if wide else _SHAFT_RADIUS
        material = mg.MeshPhongMaterial(
            color=COLORS.get(series, 0x9467BD), transparent=wide, opacity=0.5 if wide else 1.0
        )
        for joint in self.robot.joint_names:
            node = self.vis[f"sea/torque/{series}/{joint}"]
            node["shaft"].set_object(_ShiftedCylinder(1.0, 0.0, radius=r), material)
            head = _ShiftedCylinder(_HEAD_LENGTH, -_HEAD_LENGTH, radiusTop=0.0, radiusBottom=2 * r)
            node["head"].set_object(head, material)
            node["shaft"].set_transform(np.diag([1.0, _TINY, 1.0, 1.0]))  # no torque yet
            node["head"].set_transform(np.diag([1.0, _TINY, 1.0, 1.0]))
        self._series.append(series)

    def _poses(self, q: FloatArray) -> dict[str, FloatArray]:
        """World transforms [4x4] of the moving nodes at q (own data; no scale)."""
        model, data = self.robot.model, self.viz.data
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, self.geom, self.viz.visual_data)
        out = {}
        for i, g in enumerate(self.geom.geometryObjects):
            path = self.viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
            out[path] = self.viz.visual_data.oMg[i].homogeneous
        for name, fid in zip(self.robot.sensor_names, self.robot.sensor_frame_ids, strict=True):
            out[f"sea/accelerometers/{name}"] = data.oMf[fid].homogeneous
        for k, seg in enumerate(self._segments):
            direction = _align_y(seg.end - seg.start)
            direction.translation = seg.start
            out[f"sea/fallback/{seg.link}/capsule_{k}"] = (
                data.oMi[seg.joint_id] * direction
            ).homogeneous
        for e in self._ellipsoids:
            out[f"sea/fallback/{e.link}/inertia"] = (data.oMi[e.joint_id] * e.placement).homogeneous
        for k, series in enumerate(self._series):
            side = (k - 0.5 * (len(self._series) - 1)) * _SIDE_STEP
            for j, joint in enumerate(self.robot.joint_names):
                axis = self.robot.joint_axis(j)
                offset = pin.SE3(np.eye(3), np.array([side, 0.0, 0.0]))
                T = data.oMi[j + 1] * _align_y(axis) * offset
                out[f"sea/torque/{series}/{joint}"] = T.homogeneous
        return out

    def _arrow(self, tau: float) -> tuple[float, float]:
        """(signed shaft length [m], head direction ±1) for a torque [N·m]."""
        if not math.isfinite(tau) or tau == 0.0:
            return _TINY, _TINY
        length = tau / self.torque_scale
        return (length if abs(length) > _TINY else math.copysign(_TINY, length)), math.copysign(
            1.0, tau
        )

    def _check_q(self, q: ArrayLike) -> FloatArray:
        a = np.asarray(q, dtype=float)
        if a.shape != (self.robot.model.nq,) or not np.all(np.isfinite(a)):
            raise InputError(
                f"q must be finite with shape ({self.robot.model.nq},) in joint order "
                f"{list(self.robot.joint_names)}, got shape {a.shape}"
            )
        return a

    def set_camera(
        self, target: Sequence[float] | FloatArray, position: Sequence[float] | FloatArray
    ) -> None:
        """Look at ``target`` [m, world] from ``position`` [m, world].

        meshcat 0.3.2's orbit camera always looks at the scene origin, so the scene (the
        ``/meshcat`` tree, the grid and the axes) is shifted by -target instead."""
        target_a, pos = np.asarray(target, dtype=float), np.asarray(position, dtype=float)
        shift = pin.SE3(np.eye(3), -target_a).homogeneous
        for node in ("/meshcat", "/Grid", "/Axes"):
            self.vis[node].set_transform(shift)
        x, y, z = pos - target_a  # the camera node is y-up: world (x, y, z) -> (x, z, -y)
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])

    def extent(self, q: FloatArray) -> FloatArray:
        """Points [m, world] (k, 3) that bound the robot at q: the moving nodes' origins
        (visual geometries, sensors), the corners of each visual geometry's bounding box, the
        fallback capsules' ends widened by their radius and the
        inertia ellipsoids' axis ends."""
        pts = [T[:3, 3] for T in self._poses(q).values()]
        data = self.viz.data  # just updated by _poses
        for i, box in enumerate(self._boxes):
            if box is not None:
                oMg = self.viz.visual_data.oMg[i]
                pts += list(box @ oMg.rotation.T + oMg.translation)
        for seg in self._segments:
            oMj = data.oMi[seg.joint_id]
            for p in (seg.start, seg.end):
                c = oMj.act(p)
                pts += [c - self.capsule_radius, c + self.capsule_radius]
        for e in self._ellipsoids:
            oMe = data.oMi[e.joint_id] * e.placement
            for axis in range(3):
                d = oMe.rotation[:, axis] * e.radii[axis]
                pts += [oMe.translation + d, oMe.translation - d]
        return np.array(pts, dtype=float).reshape(-1, 3)

    def look_at_robot(self, q: ArrayLike | None = None) -> None:
        """Point the camera at the robot from the (0.7, 1, 0.5) direction, framing its
        bounding box (:meth:`extent`) and the plates: at q (n,), over the poses q (k, n) (a
        replay's frames: its workspace) or, by default, at :meth:`home`.

        The camera is as close as it can be with every point of the box inside the field of
        view (meshcat's camera: 75° vertical; a pane down to 0.8 as wide as high), then
        ``_FRAME_MARGIN`` times farther."""
        q_a = self.home() if q is None else np.asarray(q, dtype=float)
        pts = [self.extent(self._check_q(p)) for p in np.atleast_2d(q_a)]
        pts += [np.asarray([c.plate.position for c in self.robot.config.contacts]).reshape(-1, 3)]
        all_pts = np.concatenate(pts)
        lo, hi = np.min(all_pts, axis=0), np.max(all_pts, axis=0)
        target, distance = _framing(all_pts, 0.5 * (lo + hi))
        self.set_camera(target, target + distance * _VIEW_DIRECTION)

    # ----------------------------------------------------------------- live
    def display(self, q: ArrayLike, torques: Mapping[str, object] | None = None) -> None:
        """Show the robot at q [rad] and, optionally, torque arrows ``{series: tau (n,)}``.

        One meshcat round trip (~0.1 ms) per moving node: call it at a display rate."""
        q = self._check_q(q)
        for series in torques or {}:
            self._add_series(series)
        for path, T in self._poses(q).items():
            if path in self._mesh_scale:
                T = T @ self._mesh_scale[path]
            self.vis[path].set_transform(T)
        for series, tau in (torques or {}).items():
            tau_a = np.asarray(tau, dtype=float).reshape(-1)
            if tau_a.shape != (self.robot.n,):
                raise InputError(
                    f"torques['{series}'] must have shape ({self.robot.n},), got {tau_a.shape}"
                )
            for j, joint in enumerate(self.robot.joint_names):
                length, sign = self._arrow(float(tau_a[j]))
                node = self.vis[f"sea/torque/{series}/{joint}"]
                node["shaft"].set_transform(np.diag([1.0, length, 1.0, 1.0]))
                head = np.diag([1.0, sign, 1.0, 1.0])
                head[1, 3] = length
                node["head"].set_transform(head)

    # ----------------------------------------------------------------- replay
    def animate(
        self,
        log: SeaLog,
        estimates: EstimateSeries | None = None,
        methods: Sequence[str] = ("de",),
        *,
        compare: str | None = "auto",
        fps: float = DEFAULT_FPS,
        play: bool = True,
    ) -> int:
        """Send the log as a meshcat animation (timeline in the viewer's controls).

        Frames at ``fps`` [Hz] of log time, each from the log tick nearest to it (never one
        frame per tick). Torque arrows: ``methods`` from ``estimates``, and ``compare``:
        ``"truth"`` (the log's ground truth τ_ext), ``"ref"`` (the torque sensor, each sample
        held until the next), ``"auto"`` (truth if the log has it, else ref, else none) or
        None. ``play``: start playing at once (the still picture is then the last frame,
        else the first). Returns the number of frames.
        """
        robot = self.robot
        if tuple(log.joint_names) != tuple(robot.joint_names):
            raise InputError(
                f"the log's joints {list(log.joint_names)} are not the robot's "
                f"{list(robot.joint_names)}"
            )
        if not (math.isfinite(fps) and fps > 0):
            raise InputError(f"fps must be > 0 frames/s, got {fps}")
        series = self._torque_series(log, estimates, methods, compare)
        for name in series:
            self._add_series(name)
        t = np.asarray(log.t, dtype=float)
        n_frames = max(1, math.floor((t[-1] - t[0]) * fps + 1e-9) + 1)
        frame_t = t[0] + np.arange(n_frames) / fps
        ticks = _nearest(t, frame_t)
        q_all = log.truth.q if log.truth is not None else log.q
        anim = Animation(default_framerate=fps)
        for k, tick in enumerate(ticks):
            q = np.asarray(q_all[tick], dtype=float)
            if not np.all(np.isfinite(q)):
                continue
            frame = anim.at_frame(self.vis, k)
            for path, T in self._poses(q).items():
                frame[path].set_transform(T)
            for name, (st, tau) in series.items():
                row = tau[_nearest(st, t[tick : tick + 1])[0]]
                for j, joint in enumerate(robot.joint_names):
                    length, sign = self._arrow(float(row[j]))
                    node = frame[f"sea/torque/{name}/{joint}"]
                    node["shaft"].set_property("scale", "vector3", [1.0, length, 1.0])
                    node["head"].set_property("position", "vector3", [0.0, length, 0.0])
                    node["head"].set_property("scale", "vector3", [1.0, sign, 1.0])
        shown = np.asarray(q_all[ticks], dtype=float)
        shown = shown[np.all(np.isfinite(shown), axis=1)]
        if len(shown):  # the camera frames the replay's workspace
            self.look_at_robot(shown[:: max(1, len(shown) // _FRAMING_POSES)])
        # The still picture: when a clip ends, meshcat (three.js) puts part of the nodes back
        # to the still and leaves the others at the last frame (seen in headless Chromium),
        # so a page that plays at once gets the last frame as its still, and the end of the
        # replay is one consistent picture; a page that waits for "play" shows the first.
        still = ticks[-1] if play else ticks[0]
        q_still = np.asarray(q_all[still], dtype=float)
        if np.all(np.isfinite(q_still)):
            self.display(
                q_still,
                {
                    name: tau[_nearest(st, t[still : still + 1])[0]]
                    for name, (st, tau) in series.items()
                },
            )
        self.vis.set_animation(anim, play=play, repetitions=1)
        self._panel = self._panel_curves(log, estimates, methods if estimates is not None else ())
        self._panel_t0 = float(frame_t[0])
        return n_frames

    def busiest_joint(self) -> str:
        """The joint with the largest |τ_ext| in the last replay's first curve (truth, else
        the sensor, else the first estimator); the first joint without a replay."""
        if self._panel is None or not self._panel[1]:
            return self.robot.joint_names[0]
        values = np.abs(self._panel[1][0].values)
        peak = np.nanmax(np.where(np.isfinite(values), values, 0.0), axis=0)
        return self.robot.joint_names[int(np.argmax(peak))]

    def _panel_curves(
        self, log: SeaLog, estimates: EstimateSeries | None, methods: Sequence[str]
    ) -> tuple[FloatArray, list[Curve]]:
        """The saved page's curves: the truth and the torque sensor (held) where the log has
        them, and the drawn estimators, at the log's ticks."""
        t = np.asarray(log.t, dtype=float)
        curves = []
        if log.truth is not None:
            curves.append(Curve("truth", "truth", _css(COLORS["truth"]), False, log.truth.tau_ext))
        if log.tau_ext_ref is not None and np.isfinite(log.tau_ext_ref).any():
            curves.append(
                Curve("ref", "torque sensor (held)", "#e6a000", False,
                      _hold(log.tau_ext_ref, before=np.nan))
            )  # fmt: skip
        if estimates is not None:
            idx = _nearest(np.asarray(estimates.t, dtype=float), t)
            for m in methods:
                curves.append(
                    Curve(m, METHOD_LABELS[m], _css(COLORS[m]), m in _DASHED,
                          np.asarray(estimates[METHODS[m]], dtype=float)[idx])
                )  # fmt: skip
        return t, curves

    def _torque_series(
        self,
        log: SeaLog,
        estimates: EstimateSeries | None,
        methods: Sequence[str],
        compare: str | None,
    ) -> dict[str, tuple[FloatArray, FloatArray]]:
        out: dict[str, tuple[FloatArray, FloatArray]] = {}
        if compare == "auto":
            compare = (
                "truth"
                if log.truth is not None
                else ("ref" if log.tau_ext_ref is not None else None)
            )
        if compare == "truth":
            if log.truth is None:
                raise InputError("compare='truth' but the log has no ground truth (true.*)")
            out["truth"] = (log.t, log.truth.tau_ext)
        elif compare == "ref":
            if log.tau_ext_ref is None:
                raise InputError("compare='ref' but the log has no tau_ext_ref columns")
            out["ref"] = (log.t, _hold(log.tau_ext_ref))
        elif compare is not None:
            raise InputError(f"compare must be 'truth', 'ref', 'auto' or None, got {compare!r}")
        if estimates is not None:
            if tuple(estimates.joint_names) != tuple(self.robot.joint_names):
                raise InputError(
                    f"the estimates' joints {list(estimates.joint_names)} are not the robot's "
                    f"{list(self.robot.joint_names)}"
                )
            for m in methods:
                if m not in METHODS:
                    raise InputError(f"unknown method {m!r}; allowed: {sorted(METHODS)}")
                out[m] = (np.asarray(estimates.t, dtype=float), estimates[METHODS[m]])
        elif methods and list(methods) != ["de"]:
            raise InputError(f"methods {list(methods)} need estimates (an estimates file)")
        return out

    # ----------------------------------------------------------------- output
    def static_html(self) -> str:
        """The scene (and animation) as the server holds it, as one self-contained page."""
        return str(self.vis.static_html())

    def save(self, path: str | Path, panel_joint: str | None = None) -> Path:
        """Write :meth:`static_html` to ``path`` (opens in a browser without a server).

        ``panel_joint``: add the time-series panel (viz/page_panel.py) of the last
        :meth:`animate`'s τ_ext curves beside the 3D view, showing this joint first (the page
        lets the reader choose another)."""
        path = Path(path)
        html = self.static_html()
        if panel_joint is not None:
            if self._panel is None:
                raise InputError("a panel needs a replay: call animate(log, ...) before save")
            t, curves = self._panel
            html = add_panel(
                html, panel_html(t, curves, self.robot.joint_names, panel_joint, self._panel_t0)
            )
        return atomic_write_text(path, html)

    def serve_forever(self, poll: float = 0.25) -> None:
        """Block while the server runs (until KeyboardInterrupt); raise if it dies."""
        while self.server.alive:
            time.sleep(poll)
        code = self.server.proc.returncode if self.server.proc is not None else None
        raise ViewerError(f"the meshcat server stopped (exit code {code})")

    def close(self) -> None:
        """Close the connection and terminate the server (idempotent)."""
        window = getattr(self, "_window", None)
        if window is not None:
            with contextlib.suppress(zmq.ZMQError):
                window.close()
            self._window = None
        self.server.close()

    def __enter__(self) -> SeaViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LiveViewer(SeaViewer):
    """A viewer usable as the simulator's ``monitor`` callback: ``viewer(t, q)`` shows q.

    Decimation is the simulator's (``monitor_rate``). Example::

        with LiveViewer(robot, open=True) as viewer:
            sim.run(controller, 5.0, monitor=viewer, monitor_rate=30.0)
    """

    def __init__(self, robot: SeaRobot, **kw: Any):
        super().__init__(robot, **kw)
        self.t = float("nan")  # [s] time of the last update
        self.q: FloatArray | None = None  # [rad] q of the last update
        self.updates = 0

    def __call__(self, t: float, q: FloatArray) -> None:
        self.display(q)
        self.t, self.q = float(t), np.array(q, dtype=float)
        self.updates += 1


def _nearest(t: FloatArray, x: FloatArray) -> NDArray[np.intp]:
    """Index of the element of the sorted ``t`` nearest to each ``x``."""
    i = np.clip(np.searchsorted(t, x), 1, len(t) - 1) if len(t) > 1 else np.zeros(len(x), int)
    if len(t) > 1:
        i = np.where(np.abs(x - t[i - 1]) <= np.abs(t[i] - x), i - 1, i)
    return np.asarray(i, dtype=np.intp)


def _local_box(geometry: Any) -> FloatArray | None:
    """The 8 corners (8, 3) [m, geometry frame] of an hpp-fcl geometry's bounding box (None
    where it has none)."""
    try:
        geometry.computeLocalAABB()
        lo, hi = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
    except (AttributeError, RuntimeError):
        return None
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return None
    return np.array([[(lo, hi)[b >> k & 1][k] for k in range(3)] for b in range(8)])


def _framing(pts: FloatArray, target: FloatArray) -> tuple[FloatArray, float]:
    """Camera target [m, world] and distance [m] along ``_VIEW_DIRECTION`` that frame the
    points ``pts`` (k, 3) [m, world], starting from ``target``.

    A point at depth d toward the camera and offsets x (right), y (up, world z) from the view
    axis is inside the view at distance D when |x| <= (D - d) tan(h_x) and
    |y| <= (D - d) tan(h_y): D is the smallest distance that holds for every point, times
    ``_FRAME_MARGIN``; the target is then moved across the view (twice) so that the points'
    image is centred."""
    view = _VIEW_DIRECTION
    right = np.cross(-view, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -view)
    tan_y = math.tan(math.radians(0.5 * _CAMERA_FOV))
    tan_x = tan_y * _MIN_ASPECT
    target = np.asarray(target, dtype=float)
    for _ in range(3):
        rel = pts - target
        depth = rel @ view
        need = np.maximum(np.abs(rel @ right) / tan_x, np.abs(rel @ up) / tan_y) + depth
        distance = _FRAME_MARGIN * max(float(need.max()), 0.2)
        z = distance - depth  # [m] along the view axis, from the camera
        x, y = (rel @ right) / z, (rel @ up) / z  # image coordinates (tangents)
        target = target + distance * (
            0.5 * (x.max() + x.min()) * right + 0.5 * (y.max() + y.min()) * up
        )
    return target, distance


def _css(color: int) -> str:
    return f"#{color:06x}"


def _rgb(color: int) -> list[float]:
    return [((color >> s) & 0xFF) / 255.0 for s in (16, 8, 0)]
