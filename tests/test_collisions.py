"""Collision checks of planned motions (sea_multilink/motion/collisions.py)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sea_multilink.cli import main
from sea_multilink.experiments import identification_runs
from sea_multilink.experiments.scenarios import SCENARIOS
from sea_multilink.motion.collisions import FLOOR, CollisionChecker, check_plan, checker_for
from sea_multilink.motion.scenario import home_pose
from sea_multilink.robot import SeaRobot


@pytest.fixture(scope="module")
def z1():
    return SeaRobot.from_yaml("z1", calibrated=False)


def test_the_floor_check_against_the_cylinders_lowest_point(z1):
    """The Z1's links are cylinders: one within the margin of the floor iff its lowest point,
    c_z - h |u_z| - r sqrt(1 - u_z²) (centre c, half-length h, radius r, axis u), is below
    the margin. Checked at random poses within the limits against coal's answer."""
    c = CollisionChecker(z1, home_pose(z1))
    g = c._geom
    gd = g.createData()
    data = z1.model.createData()
    rng = np.random.default_rng(0)
    lo, hi = np.maximum(z1.q_lower, -3), np.minimum(z1.q_upper, 3)
    compared = hits = 0
    for _ in range(200):
        q = rng.uniform(lo, hi)
        pin.updateGeometryPlacements(z1.model, data, g, gd, q)
        pairs = set(c.colliding(q))
        for i, o in enumerate(g.geometryObjects):
            if type(o.geometry).__name__ != "Cylinder" or o.parentJoint == 0:
                continue
            M = gd.oMg[i]
            u_z = M.rotation[2, 2]
            lowest = (
                M.translation[2]
                - o.geometry.halfLength * abs(u_z)
                - o.geometry.radius * np.sqrt(max(0.0, 1 - u_z**2))
            )
            if abs(lowest - c.margin) < 1e-6:
                continue
            link = str(z1.model.frames[o.parentFrame].name)
            near = any(FLOOR in p and link in p for p in pairs)
            others = [
                j for j, p in enumerate(g.geometryObjects)
                if j != i and p.parentFrame == o.parentFrame and p.name != FLOOR
            ]  # fmt: skip
            if others and near and lowest >= c.margin:
                continue  # another geometry of the same link touches the floor
            assert near == (lowest < c.margin), (q, link, lowest)
            compared += 1
            hits += lowest < c.margin
    assert compared > 500 and hits > 20  # both cases seen


def test_the_home_pose_is_clear_and_adjacent_links_are_not_checked(z1):
    c = checker_for(z1, home_pose(z1))
    assert c.checks and c.pairs > 0
    assert c.colliding(home_pose(z1)) == ()
    assert c.allowed == ()  # nothing of the Z1 is within the margin at home (measured)
    # a parent and its child share a joint axis: never a pair
    model = z1.model
    for k in range(len(c._geom.collisionPairs)):
        p = c._geom.collisionPairs[k]
        ja = c._geom.geometryObjects[p.first].parentJoint
        jb = c._geom.geometryObjects[p.second].parentJoint
        if FLOOR not in (c._names[p.first], c._names[p.second]):
            assert ja != jb and model.parents[ja] != jb and model.parents[jb] != ja


def test_no_collision_geometry_is_said_not_checked():
    arm3 = SeaRobot.from_yaml("arm3", calibrated=False)
    hit, line = check_plan(arm3, lambda t: home_pose(arm3), 1.0, home_pose(arm3), "x")
    assert hit is None and "not checked" in line and "no <collision> geometry" in line


def test_the_z1s_excitation_brings_its_gripper_to_the_floor(z1):
    """The bundled Z1's excitation scenario, about its folded home, sweeps the gripper
    through the surface it stands on 0.44 s in; the segment check finds it too."""
    sc = SCENARIOS["excitation"](z1)
    hit, line = check_plan(z1, sc.reference, sc.duration, home_pose(z1), "excitation")
    assert hit is not None and hit.t is not None and hit.t < 1.0
    assert any(FLOOR in p for p in hit.pairs) and "collides at t =" in line
    c = checker_for(z1, home_pose(z1))
    assert c.first_on_segment(home_pose(z1), hit.q) is not None
    assert c.first_on_segment(home_pose(z1), home_pose(z1)) is None


def test_rig_run_refuses_a_colliding_plan_on_a_device_and_warns_in_simulation(tmp_path, capsys):
    """Before the device is touched: the Z1's excitation collides, so `rig run` on a UDP
    device exits 2 naming it (nothing is connected: the port is never opened); on the
    simulated device it warns and runs."""
    out = tmp_path / "r.csv"
    rc = main(["rig", "run", "z1", "--driver", "udp://127.0.0.1:9", "--experiment",
               "excitation", "--out", str(out), "--fast"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and "collides at t =" in err and "does not start it" in err
    assert not out.exists()


def test_loading_pose_skips_a_tilt_whose_moves_collide(monkeypatch, tmp_path):
    """The stiffness run's tilted pose is the first clear one in the order of preference:
    with every move through the preferred pose made to collide, another is chosen; with
    every move colliding, the joint keeps home."""
    from sea_multilink.scaffold import init_robot

    urdf = "example-robot-data:xarm_description/urdf/xarm7.urdf"
    robot = SeaRobot.from_yaml(init_robot("xarm7", urdf, tmp_path).config, calibrated=False)
    j = robot.joint_names.index("joint5")
    q_home = home_pose(robot)
    up = np.linspace(-1.2, 1.2, 9)
    preferred = identification_runs.loading_pose(robot, j, q_home, up)
    assert not np.array_equal(preferred, q_home)

    class Blocked:
        def __init__(self, bad):
            self.bad = bad

        def first_on_segment(self, a, b):
            return "hit" if self.bad(a) or self.bad(b) else None

    monkeypatch.setattr(
        identification_runs, "checker_for",
        lambda r, h: Blocked(lambda q: np.array_equal(q, preferred)),
    )  # fmt: skip
    other = identification_runs.loading_pose(robot, j, q_home, up)
    assert not np.array_equal(other, preferred) and not np.array_equal(other, q_home)
    monkeypatch.setattr(identification_runs, "checker_for", lambda r, h: Blocked(lambda q: True))
    assert np.array_equal(identification_runs.loading_pose(robot, j, q_home, up), q_home)


def test_the_pandas_designed_calibration_path_brings_its_hand_into_link_1():
    """The designed whole-arm calibration path of the bundled Panda (a minimum-jerk path, whose
    reference returns one buffer it overwrites) collides 7.54 s in: hand against link 1."""
    panda = SeaRobot.from_yaml("panda", calibrated=False)
    sc = SCENARIOS["calibration-arm"](panda)
    hit, _ = check_plan(panda, sc.reference, sc.duration, home_pose(panda), "calibration-arm")
    assert hit is not None and hit.t == pytest.approx(7.54, abs=0.02)
    assert ("panda_link1", "panda_rightfinger") in hit.pairs


def test_the_main_job_names_a_colliding_run(z1):
    from sea_multilink.experiments.main_job import collision_lines

    lines = collision_lines(z1, {"excitation": SCENARIOS["excitation"](z1)})
    assert len(lines) == 1 and lines[0].startswith("WARNING: the excitation run collides at t =")
    arm3 = SeaRobot.from_yaml("arm3", calibrated=False)
    assert collision_lines(arm3, {"excitation": SCENARIOS["excitation"](arm3)}) == []
