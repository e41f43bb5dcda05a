"""The meshcat viewer against a real meshcat server on loopback, and its saved page in a
headless Chromium (skipped only where /usr/bin/chromium is absent)."""

from __future__ import annotations

import argparse
import base64
import dataclasses
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
import webbrowser
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from sea_multilink.cli import view as viz_cli
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimates_file import write_estimates
from sea_multilink.estimation.estimator import estimate_log
from sea_multilink.experiments.scenarios import run_scenario, seven_stage
from sea_multilink.log import write_log
from sea_multilink.robot import SeaRobot
from sea_multilink.sim.simulator import Simulator, zero_torque
from sea_multilink.viz.fallback import ellipsoid_radii, fallback_shapes
from sea_multilink.viz.meshcat_viewer import (
    LiveViewer,
    MeshcatServer,
    MissingMeshWarning,
    SeaViewer,
    ViewerError,
    _hold,
    free_port,
    open_browser,
    visual_model,
)
from sea_multilink.viz.page_panel import PANEL_WIDTH
from sea_multilink.viz.urdf_meshes import resolve_mesh, visual_urdf

CHROMIUM = Path("/usr/bin/chromium")
DURATION = 0.5  # [s] of seven-stage: the start of the approach


@pytest.fixture(scope="module")
def robot():
    return SeaRobot.from_yaml("paper_rig", calibrated=False)


@pytest.fixture(scope="module")
def run(robot, tmp_path_factory):
    """A short seven-stage log and its estimates, in memory and as files; it starts 0.2 rad
    off the reference, so the link swings (the first stage alone would hold still)."""
    scenario = seven_stage(robot)
    scenario = dataclasses.replace(scenario, duration=DURATION, q0=scenario.q0 - 0.2)
    result = run_scenario(robot, scenario, seed=3)
    est = estimate_log(robot, result.log)
    d = tmp_path_factory.mktemp("view")
    write_log(d / "log.csv", result.log)
    write_estimates(d / "est.csv", est)
    return result.log, est, d


def scene_commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a static page (what the server holds)."""
    blobs = re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def tracks(animation_cmd: dict) -> dict[str, dict[str, list]]:
    """{node path: {track name: [(frame, value), ...]}} of a set_animation command."""
    out: dict[str, dict[str, list]] = {}
    for a in animation_cmd["animations"]:
        out[a["path"]] = {
            t["name"]: [(k["time"], k["value"]) for k in t["keys"]] for t in a["clip"]["tracks"]
        }
    return out


def link_pose(robot, q):
    """World placement of the rig's link geometry at q (from Pinocchio, not the viewer)."""
    geom = visual_model(robot)
    data, gdata = robot.model.createData(), geom.createData()
    pin.forwardKinematics(robot.model, data, np.atleast_1d(q))
    pin.updateGeometryPlacements(robot.model, data, geom, gdata)
    return gdata.oMg[geom.getGeometryId("link_0")]


def http_get(url: str) -> tuple[int, str]:
    with urllib.request.urlopen(url, timeout=5) as r:
        return r.status, r.read().decode("utf-8", "replace")


def test_server_holds_scene_and_decimated_animation(robot, run):
    log, est, _ = run
    port = free_port()
    with SeaViewer(robot, port=port) as viewer:  # --port N
        assert viewer.port == port and viewer.zmq_port != port
        assert viewer.url == f"http://127.0.0.1:{port}/static/"
        status, page = http_get(viewer.url)
        assert status == 200 and "meshcat" in page.lower()
        n_frames = viewer.animate(log, est, ["de", "mob"], compare="truth", fps=30.0)
        html = viewer.static_html()  # asked of the server over zmq: its scene tree
    cmds = scene_commands(html)
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    expected = {
        "/meshcat/paper_rig/visuals/base_0",
        "/meshcat/paper_rig/visuals/link_0",
        "/meshcat/sea/accelerometers/acc",
        "/meshcat/sea/plates/plate",
    } | {
        f"/meshcat/sea/torque/{s}/joint/{p}"
        for s in ("truth", "de", "mob")
        for p in ("shaft", "head")
    }
    assert expected <= objects, expected - objects
    # the plate box: its face through the plate's position, normal along its z axis
    plate = next(
        c for c in cmds if c["type"] == "set_transform" and c["path"] == "/meshcat/sea/plates/plate"
    )
    T = np.array(plate["matrix"]).reshape(4, 4).T
    cfg = robot.config.contacts[0].plate
    n = np.array(cfg.normal) / np.linalg.norm(cfg.normal)
    np.testing.assert_allclose(T[:3, 2], n, atol=1e-9)
    np.testing.assert_allclose(T[:3, 3] + 0.0025 * n, cfg.position, atol=1e-9)

    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1
    tr = tracks(anims[0])
    # decimated to 30 fps: 0.5 s of 2 ms ticks is 250 ticks but 15 frames
    assert n_frames == 15 == len(tr["/meshcat/paper_rig/visuals/link_0"][".position"])
    assert len(log.t) == 250
    for k in (0, 7, 14):
        tick = int(np.argmin(np.abs(log.t - k / 30.0)))
        q = log.truth.q[tick]
        M = link_pose(robot, q)
        frame, pos = tr["/meshcat/paper_rig/visuals/link_0"][".position"][k]
        assert frame == k
        np.testing.assert_allclose(pos, M.translation, atol=1e-6)
        _, quat = tr["/meshcat/paper_rig/visuals/link_0"][".quaternion"][k]  # x y z w
        R = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).matrix()
        np.testing.assert_allclose(R, M.rotation, atol=1e-6)
        # the arrows: shaft length = tau / 20 N·m per m, for the truth and each estimator
        for series, tau in (("truth", log.truth.tau_ext), ("de", est["tau_de"])):
            _, scale = tr[f"/meshcat/sea/torque/{series}/joint/shaft"][".scale"][k]
            assert scale[1] == pytest.approx(tau[tick, 0] / 20.0, abs=1e-6)
    # the still picture of a page that plays at once is the last frame (where meshcat leaves
    # part of the scene when the clip ends), with its arrows
    shaft = [
        c
        for c in cmds
        if c["type"] == "set_transform" and c["path"] == "/meshcat/sea/torque/de/joint/shaft"
    ][-1]
    last = int(np.argmin(np.abs(log.t - 14 / 30.0)))
    tau0 = est["tau_de"][last, 0]
    expected_length = tau0 / 20.0 if np.isfinite(tau0) and tau0 != 0 else 1e-6
    assert np.array(shaft["matrix"]).reshape(4, 4).T[1, 1] == pytest.approx(expected_length)
    # the accelerometer triad moves with the link
    acc = tr["/meshcat/sea/accelerometers/acc"][".position"]
    assert np.linalg.norm(np.subtract(acc[0][1], acc[-1][1])) > 1e-4


def test_two_viewers_get_different_ports_and_close_their_servers(robot):
    a = SeaViewer(robot)
    b = SeaViewer(robot)
    try:
        ports = {a.port, a.zmq_port, b.port, b.zmq_port}
        assert len(ports) == 4
        assert {6000, 7000}.isdisjoint(ports)  # not meshcat's fixed defaults
        for v in (a, b):
            assert http_get(v.url)[0] == 200
        procs = [a.server.proc, b.server.proc]
    finally:
        a.close()
        b.close()
    assert all(p is not None and p.poll() is not None for p in procs)
    with pytest.raises(OSError):
        http_get(a.url)
    a.close()  # idempotent


def test_a_server_that_cannot_start_is_a_clear_error(robot):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        taken = s.getsockname()[1]
        start = time.monotonic()
        with pytest.raises(ViewerError, match=f"web port {taken}"):
            SeaViewer(robot, port=taken)
        assert time.monotonic() - start < 10.0
    with pytest.raises(ViewerError, match="did not start within"):
        MeshcatServer(timeout=0.001)
    assert isinstance(ViewerError("x"), RuntimeError)


def test_live_viewer_as_simulator_monitor(robot):
    sim = Simulator(robot, seed=0, contacts=False)
    sim.reset(q0=np.array([0.6]))
    with LiveViewer(robot) as viewer:
        sim.run(zero_torque, 0.3, monitor=viewer, monitor_rate=30.0)
        html = viewer.static_html()
    # decimated by the simulator: ~30 Hz of 0.3 s, not 150 ticks
    assert 8 <= viewer.updates <= 11
    last = [
        c
        for c in scene_commands(html)
        if c["type"] == "set_transform" and c["path"] == "/meshcat/paper_rig/visuals/link_0"
    ][-1]
    T = np.array(last["matrix"]).reshape(4, 4).T
    M = link_pose(robot, viewer.q)
    np.testing.assert_allclose(T[:3, 3], M.translation, atol=1e-6)
    assert abs(viewer.q[0] - 0.6) > 0.01  # it swung: the server got the moving link


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sea-multilink")
    viz_cli.register(p.add_subparsers(dest="command", required=True))
    return p


def test_cli_view_save_writes_a_static_page(run, tmp_path, capsys):
    _, _, d = run
    out = tmp_path / "view.html"
    args = _parser().parse_args(
        ["view", "paper_rig", str(d / "log.csv"), "--estimates", str(d / "est.csv"),
         "--methods", "de,mob", "--save", str(out)]
    )  # fmt: skip
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    assert "15 frames" in printed and "saved" in printed
    assert "['truth', 'de', 'mob'] at 20 N·m per m" in printed
    cmds = scene_commands(out.read_text())
    assert sum(c["type"] == "set_animation" for c in cmds) == 1
    paths = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert {"/meshcat/sea/torque/de/joint/shaft", "/meshcat/sea/torque/mob/joint/shaft"} <= paths
    # the time-series panel beside the 3D view: the truth, the force sensor and the estimators
    assert "the panel shows joint 'joint'" in printed
    text = out.read_text()
    data = json.loads(re.search(r"<script id='sea-panel-data'[^>]*>(.*?)</script>", text).group(1))
    assert [c["name"] for c in data["curves"]] == ["truth", "ref", "de", "mob"]
    assert len(data["t"]) == 250 and data["t0"] == pytest.approx(0.0)
    with pytest.raises(SystemExit):
        _parser().parse_args(["view", "paper_rig", "x.csv", "--methods", "de,xyz"])


def test_cli_view_serves_until_ctrl_c(run, tmp_path):
    _, _, d = run
    code = (
        # Ctrl-C as a terminal's foreground job gets it: the test may run where SIGINT is
        # ignored (under /usr/bin/time, a shell's `&`), which a child would inherit
        "import argparse, signal, sys\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "from sea_multilink.cli.view import register\n"
        "p = argparse.ArgumentParser(); register(p.add_subparsers())\n"
        "a = p.parse_args(sys.argv[1:]); sys.exit(a.func(a))\n"
    )
    env = {**os.environ, "BROWSER": "/bin/false"}  # --open: no browser, no error
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "view", "paper_rig", str(d / "log.csv"), "--open"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        lines = []
        # generous: loading and animating took over 30 s on a loaded 2-core machine (the
        # suite niced beside another one), and a deadline hit read as a missing URL line
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            assert line, f"view exited early: {proc.stderr.read()}"
            lines.append(line)
            if line.startswith("serving"):
                break
        assert lines and lines[-1].startswith("serving"), f"not serving after 180 s: {lines}"
        url = next(x for x in lines if x.startswith("meshcat: ")).split()[1]
        assert http_get(url)[0] == 200
        assert any("no browser" in x for x in lines)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "stopped" in out and "Traceback" not in err
    with pytest.raises(OSError):
        http_get(url)  # the server went with it


def test_the_server_does_not_outlive_a_killed_viewer():
    code = (
        "import time\n"
        "from sea_multilink.robot import SeaRobot\n"
        "from sea_multilink.viz.meshcat_viewer import SeaViewer\n"
        "v = SeaViewer(SeaRobot.from_yaml('paper_rig', calibrated=False))\n"
        "print(v.url, flush=True)\n"
        "time.sleep(60)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        url = proc.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:"), url
        assert http_get(url)[0] == 200
    finally:
        proc.kill()  # SIGKILL: no atexit, no close()
        proc.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            http_get(url)
        except OSError:
            break
        time.sleep(0.1)
    else:
        pytest.fail(f"the server at {url} still answers 10 s after its viewer was killed")


def test_reference_samples_are_held_until_the_next():
    nan = np.nan
    ref = np.array([[nan, 1.0], [2.0, nan], [nan, nan], [3.0, 4.0], [nan, nan]])
    np.testing.assert_array_equal(
        _hold(ref), [[0.0, 1.0], [2.0, 1.0], [2.0, 1.0], [3.0, 4.0], [3.0, 4.0]]
    )


def test_open_browser_without_a_browser(monkeypatch):
    def none(*a, **k):
        raise webbrowser.Error("could not locate runnable browser")

    monkeypatch.setattr(webbrowser, "open", none)
    assert open_browser("http://127.0.0.1:1/") is False
    assert 0 < free_port() < 65536


def _screenshot(html: Path, png: Path, profile: Path) -> np.ndarray:
    import matplotlib.image

    cmd = [
        str(CHROMIUM),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-quic",
        "--enable-unsafe-swiftshader",  # WebGL on the CPU (SwiftShader)
        f"--user-data-dir={profile}",
        f"--screenshot={png}",
        "--window-size=800,600",
        "--virtual-time-budget=5000",  # let the page load and WebGL draw
        html.as_uri(),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert png.exists(), f"chromium wrote no screenshot (exit {r.returncode}): {r.stderr[-800:]}"
    return np.asarray(matplotlib.image.imread(str(png)))[..., :3]


@pytest.mark.skipif(
    not CHROMIUM.exists(), reason="/usr/bin/chromium is absent (apt-get install chromium)"
)
def test_saved_page_draws_the_robot_in_chromium(robot, run, tmp_path):
    log, _, _ = run
    pages = {}
    with SeaViewer(robot, background=(0x000000, 0x000000)) as viewer:
        viewer.animate(log, compare=None, play=False)
        for node in ("/Grid", "/Axes"):
            viewer.vis[node].set_property("visible", False)
        pages["robot"] = viewer.save(tmp_path / "robot.html")
        viewer.vis["/meshcat/paper_rig"].set_property("visible", False)  # the control image
        pages["hidden"] = viewer.save(tmp_path / "hidden.html")
    img = {
        k: _screenshot(p, tmp_path / f"{k}.png", tmp_path / f"profile-{k}")
        for k, p in pages.items()
    }
    h, w, _ = img["robot"].shape
    assert (h, w) == (600, 800)
    # the rig's column and link are grey-white boxes; the background is black
    grey = {k: (a.min(axis=2) > 0.25) & (np.ptp(a, axis=2) < 0.08) for k, a in img.items()}
    centre = (slice(h // 8, 7 * h // 8), slice(w // 4, 3 * w // 4))
    drawn = grey["robot"][centre].mean()
    assert drawn > 0.01, f"only {drawn:.2%} robot pixels in the centre"
    assert grey["robot"].sum() > 20 * max(grey["hidden"].sum(), 1)
    # nearly all of the robot inside the centre region (the camera looks at it)
    assert grey["robot"][centre].sum() > 0.95 * grey["robot"].sum()
    # the plate (gold) is drawn in both
    gold = {k: (a[..., 0] > a[..., 2] + 0.15) & (a[..., 1] > a[..., 2]) for k, a in img.items()}
    assert gold["robot"].sum() > 100 and gold["hidden"].sum() > 100


# --------------------------------------------------------------------------- a user's robot
BARE_JOINT = """
  <joint name="{name}" type="revolute">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/>
  </joint>"""
BARE_LINKS = {  # link: (mass [kg], COM [m], (ixx, iyy, izz) [kg m^2])
    "base": (3.0, "0 0 0.05", (0.01, 0.01, 0.01)),
    "l1": (2.0, "0 0 0.1", (0.008, 0.008, 0.002)),
    "l2": (1.5, "0.15 0 0", (0.001, 0.012, 0.012)),
    "l3": (1.0, "0.12 0 0", (0.0005, 0.006, 0.006)),
}
BARE_JOINTS = [  # name, parent, child, origin xyz, rpy, axis
    ("j1", "base", "l1", "0 0 0.1", "0 0 0", "0 0 1"),
    ("j2", "l1", "l2", "0 0 0.2", "0.3 0 0", "0 1 0"),
    ("j3", "l2", "l3", "0.3 0 0", "0 0 0.2", "0 1 0"),
]
SEA = (
    "stiffness: 800, motor_inertia: 0.2, motor_viscous: 0.5, motor_coulomb: 0.3, "
    "link_viscous: 0.01, gear_ratio: 100, motor_encoder_bits: 14, link_encoder_bits: 17, "
    "torque_limit: 40"
)


def write_bare_robot(d: Path, visuals: dict[str, str] | None = None) -> Path:
    """An unseen 3-joint arm whose links have inertials only (and ``visuals``: link -> mesh
    file name); returns its config's path."""
    links = ""
    for name, (m, com, (ixx, iyy, izz)) in BARE_LINKS.items():
        visual = ""
        if visuals and name in visuals:
            visual = f'<visual><geometry><mesh filename="{visuals[name]}"/></geometry></visual>'
        links += (
            f'\n  <link name="{name}">{visual}<inertial><origin xyz="{com}"/>'
            f'<mass value="{m}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" '
            f'izz="{izz}"/></inertial></link>'
        )
    joints = "".join(
        BARE_JOINT.format(name=n, parent=p, child=c, xyz=x, rpy=r, axis=a)
        for n, p, c, x, r, a in BARE_JOINTS
    )
    (d / "bare3.urdf").write_text(
        f'<?xml version="1.0"?>\n<robot name="bare3">{links}{joints}\n</robot>\n'
    )
    yaml = "name: bare3\nurdf: bare3.urdf\nTs: 0.002\nhome: [0.0, 0.4, -0.8]\njoints:\n"
    yaml += "".join(f"  - {{name: {n}, {SEA}}}\n" for n, *_ in BARE_JOINTS)
    (d / "bare3.yaml").write_text(yaml)
    return d / "bare3.yaml"


@pytest.fixture(scope="module")
def bare(tmp_path_factory):
    """The inertia-only arm, a 0.6 s fall under gravity from home, and its estimates."""
    d = tmp_path_factory.mktemp("bare")
    robot = SeaRobot.from_yaml(str(write_bare_robot(d)))
    sim = Simulator(robot, seed=0, contacts=False)
    sim.reset(q0=np.array(robot.config.home))
    log = sim.run(zero_torque, 0.6).log
    return robot, log, estimate_log(robot, log)


def test_ellipsoid_of_inertia_recovers_a_solid_ellipsoid():
    m, (a, b, c) = 2.0, (0.3, 0.1, 0.05)
    moments = m / 5.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    np.testing.assert_allclose(ellipsoid_radii(m, moments), [a, b, c], rtol=1e-12)
    # a thin rod along x (I_xx = 0): the x semi-axis is sqrt(5/2 * 2 I / m), the others 1 mm
    rod = ellipsoid_radii(1.0, np.array([0.0, 0.01, 0.01]))
    np.testing.assert_allclose(rod, [np.sqrt(5.0 / 2.0 * 0.02), 1e-3, 1e-3])


def test_fallback_shapes_of_an_inertia_only_urdf(bare):
    robot, _, _ = bare
    segments, ellipsoids = fallback_shapes(robot.model, robot.urdf_path, list(BARE_LINKS))
    by_link = {s.link: s for s in segments}
    assert set(by_link) == set(BARE_LINKS)  # every link: to its child's joint or its COM
    # l2 runs from joint j2 to joint j3's origin (0.3, 0, 0) in j2's frame; l3, a leaf, to its COM
    np.testing.assert_allclose(by_link["l2"].end, [0.3, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(by_link["l3"].end, [0.12, 0.0, 0.0], atol=1e-12)
    assert by_link["base"].joint_id == 0 and by_link["l3"].joint_id == 3
    e = {x.link: x for x in ellipsoids}["l2"]
    np.testing.assert_allclose(e.placement.translation, [0.15, 0.0, 0.0], atol=1e-12)
    # the long axis along the link (x): principal moment 0.001 is the smallest
    long_axis = e.placement.rotation[:, int(np.argmax(e.radii))]
    assert abs(long_axis[0]) == pytest.approx(1.0)
    m, (ixx, iyy, izz) = BARE_LINKS["l2"][0], BARE_LINKS["l2"][2]
    assert max(e.radii) == pytest.approx(np.sqrt(5.0 / (2.0 * m) * (iyy + izz - ixx)))


@pytest.mark.skipif(
    not CHROMIUM.exists(), reason="/usr/bin/chromium is absent (apt-get install chromium)"
)
def test_inertia_only_robot_is_drawn_framed_with_its_panel(bare, tmp_path):
    robot, log, est = bare
    with SeaViewer(robot, background=(0x000000, 0x000000)) as viewer:
        assert viewer.fallback_links == tuple(BARE_LINKS)
        viewer.animate(log, est, ["de", "mob"], compare="truth")
        for node in ("/Grid", "/Axes"):
            viewer.vis[node].set_property("visible", False)
        page = viewer.save(tmp_path / "bare.html", panel_joint="j2")
    text = page.read_text()
    assert "<script src=" not in text  # self-contained: nothing fetched from the network
    data = json.loads(re.search(r"<script id='sea-panel-data'[^>]*>(.*?)</script>", text).group(1))
    assert [c["name"] for c in data["curves"]] == ["truth", "de", "mob"]
    assert data["joints"][data["selected"]] == "j2"
    img = _screenshot(page, tmp_path / "bare.png", tmp_path / "profile")
    h, w, _ = img.shape
    pane_w = int(w * (100 - PANEL_WIDTH) / 100)
    pane, panel = img[:, : pane_w - 2], img[:, pane_w + 2 :]
    # the 3D pane: the fallback's cyan capsules are there, and the robot fills the view
    r, g, b = pane[..., 0], pane[..., 1], pane[..., 2]
    cyan = (b > r + 0.15) & (g > r + 0.1)
    assert cyan.sum() > 300, f"{cyan.sum()} capsule pixels"
    drawn = pane.max(axis=2) > 0.12  # anything of the robot on the black background
    drawn[:20] = False  # meshcat's "Open Controls" label
    rows, cols = np.nonzero(drawn)
    box_h, box_w = (rows.max() - rows.min()) / h, (cols.max() - cols.min()) / pane.shape[1]
    assert max(box_h, box_w) > 0.45, f"robot box {box_w:.0%} x {box_h:.0%} of the pane"
    assert rows.min() > 0 and rows.max() < h - 1 and cols.min() > 0 and cols.max() < pane_w - 3
    # the panel: white, with the DE curve (red) and the MOB curve (blue)
    red = (panel[..., 0] > 0.6) & (panel[..., 1] < 0.4) & (panel[..., 2] < 0.4)
    blue = (panel[..., 2] > 0.55) & (panel[..., 0] < 0.35)
    assert red.sum() > 100 and blue.sum() > 100, (red.sum(), blue.sum())
    assert (panel.min(axis=2) > 0.9).mean() > 0.5  # mostly white


@pytest.mark.skipif(
    not CHROMIUM.exists(), reason="/usr/bin/chromium is absent (apt-get install chromium)"
)
def test_panel_cursor_follows_the_animation(bare, tmp_path):
    robot, log, est = bare
    with SeaViewer(robot) as viewer:
        viewer.animate(log, est, ["de"], compare="truth", play=True)
        page = viewer.save(tmp_path / "play.html", panel_joint="j1")
    dom = subprocess.run(
        [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-unsafe-swiftshader", f"--user-data-dir={tmp_path / 'profile'}",
         "--virtual-time-budget=3000", "--dump-dom", page.as_uri()],
        capture_output=True, text=True, timeout=60,
    ).stdout  # fmt: skip
    cursor = float(re.search(r'id="sea-panel" data-cursor="([0-9.]+)"', dom).group(1))
    # 3 s of page time: the 0.6 s animation has played to its last frame (0.5667 s at 30 fps)
    assert cursor == pytest.approx(17 / 30.0, abs=1e-3)
    assert dom.count('class="sea-curve"') == 2  # truth and DE, drawn by the page's script


def test_save_with_a_panel_needs_a_replay(robot, tmp_path):
    with SeaViewer(robot) as viewer, pytest.raises(InputError, match="needs a replay"):
        viewer.save(tmp_path / "x.html", panel_joint="joint")


# a tetrahedron, as an ASCII STL
STL = """solid t
facet normal 0 0 -1
outer loop
vertex 0 0 0
vertex 0.05 0 0
vertex 0 0.05 0
endloop
endfacet
facet normal 0 -1 0
outer loop
vertex 0 0 0
vertex 0 0 0.05
vertex 0.05 0 0
endloop
endfacet
facet normal -1 0 0
outer loop
vertex 0 0 0
vertex 0 0.05 0
vertex 0 0 0.05
endloop
endfacet
facet normal 1 1 1
outer loop
vertex 0.05 0 0
vertex 0 0 0.05
vertex 0 0.05 0
endloop
endfacet
endsolid t
"""


def test_mesh_paths_are_resolved_and_a_missing_mesh_is_named(tmp_path, monkeypatch, capsys):
    pkgs = tmp_path / "ros"
    (pkgs / "mypkg" / "meshes").mkdir(parents=True)
    (pkgs / "mypkg" / "meshes" / "l1.stl").write_text(STL)
    robot_dir = tmp_path / "robot"
    (robot_dir / "meshes").mkdir(parents=True)
    (robot_dir / "meshes" / "l3.stl").write_text(STL)
    cfg = write_bare_robot(
        robot_dir,
        {"l1": "package://mypkg/meshes/l1.stl", "l2": "package://mypkg/meshes/gone.stl",
         "l3": "meshes/l3.stl"},
    )  # fmt: skip
    urdf = robot_dir / "bare3.urdf"
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(pkgs))
    found, _ = resolve_mesh("package://mypkg/meshes/l1.stl", urdf)
    assert found == (pkgs / "mypkg" / "meshes" / "l1.stl").resolve()
    assert resolve_mesh("meshes/l3.stl", urdf)[0] == (robot_dir / "meshes" / "l3.stl").resolve()
    # a package whose folder is not named like it: the path below the URDF's folders
    moved = resolve_mesh("package://renamed_pkg/meshes/l3.stl", urdf)[0]
    assert moved == (robot_dir / "meshes" / "l3.stl").resolve()
    assert resolve_mesh("package://mypkg/meshes/gone.stl", urdf)[0] is None
    # example-robot-data's own package:// URIs, from its installed share folder
    panda = "package://example-robot-data/robots/panda_description/meshes/visual/link0.dae"
    assert resolve_mesh(panda, urdf)[0] is not None
    visuals = visual_urdf(urdf)
    assert [(m.link, m.filename) for m in visuals.missing] == [
        ("l2", "package://mypkg/meshes/gone.stl")
    ]
    assert str(pkgs) in visuals.missing[0].searched
    assert visuals.bare_links == ("base", "l2")
    robot = SeaRobot.from_yaml(str(cfg))
    with pytest.warns(
        MissingMeshWarning, match=r"link 'l2': mesh 'package://mypkg/meshes/gone.stl' not found"
    ):
        viewer = SeaViewer(robot)
    with viewer:
        html = viewer.static_html()
        assert viewer.fallback_links == ("base", "l2")
    objects = {c["path"] for c in scene_commands(html) if c["type"] == "set_object"}
    assert {"/meshcat/bare3/visuals/l1_0", "/meshcat/bare3/visuals/l3_0"} <= objects
    assert "/meshcat/sea/fallback/l2/inertia" in objects
    assert not any(p.startswith("/meshcat/sea/fallback/l1/") for p in objects)
    # the command line says which mesh, once, and goes on
    sim = Simulator(robot, seed=0, contacts=False)
    sim.reset(q0=np.array(robot.config.home))
    write_log(tmp_path / "log.csv", sim.run(zero_torque, 0.1).log)
    args = _parser().parse_args(
        ["view", str(cfg), str(tmp_path / "log.csv"), "--save", str(tmp_path / "v.html")]
    )
    assert args.func(args) == 0
    out = capsys.readouterr()
    assert out.err.count("gone.stl") == 1 and "Traceback" not in out.err
    assert "links without visuals, drawn as capsules + inertia ellipsoids: base, l2" in out.out
