"""The meshcat viewer against a real meshcat server on loopback, and its saved page in a
headless Chromium (skipped only where /usr/bin/chromium is absent)."""

from __future__ import annotations

import argparse
import base64
import dataclasses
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
from sea_multilink.estimation.estimates_file import write_estimates
from sea_multilink.estimation.estimator import estimate_log
from sea_multilink.experiments.scenarios import run_scenario, seven_stage
from sea_multilink.log import write_log
from sea_multilink.robot import SeaRobot
from sea_multilink.sim.simulator import Simulator, zero_torque
from sea_multilink.viz.meshcat_viewer import (
    LiveViewer,
    MeshcatServer,
    SeaViewer,
    ViewerError,
    _hold,
    free_port,
    open_browser,
    visual_model,
)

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
    # the still picture (before playing) shows the first frame's arrows
    shaft = [
        c
        for c in cmds
        if c["type"] == "set_transform" and c["path"] == "/meshcat/sea/torque/de/joint/shaft"
    ][-1]
    tau0 = est["tau_de"][0, 0]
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
    with pytest.raises(SystemExit):
        _parser().parse_args(["view", "paper_rig", "x.csv", "--methods", "de,xyz"])


def test_cli_view_serves_until_ctrl_c(run, tmp_path):
    _, _, d = run
    code = (
        "import argparse, sys\n"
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
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            assert line, f"view exited early: {proc.stderr.read()}"
            lines.append(line)
            if line.startswith("serving"):
                break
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
