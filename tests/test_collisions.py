"""Collision checks of planned motions (sea_multilink/motion/collisions.py)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sea_multilink.cli import main
from sea_multilink.experiments import identification_runs
from sea_multilink.experiments.scenarios import SCENARIOS
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.motion.clear_fourier import driving_joints
from sea_multilink.motion.collisions import (
    CHECK_STEP_RAD,
    CLEAR_BACK_OFF,
    FLOOR,
    CollisionChecker,
    check_plan,
    checker_for,
)
from sea_multilink.motion.scenario import Scenario, home_pose
from sea_multilink.motion.trajectory import MinJerkPath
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


#: A pose of the Z1's old calibration swing (joint 2 from home by +0.12 rad): the gripper in
#: the surface it stands on (docs/identification.md, "Collisions", the table before).
Z1_GRIPPER_IN_FLOOR = [0.0, 2.124, -1.5, 1.071, 0.0, 0.0]


def _z1_into_the_floor(z1, **kw):
    """A run that brings the Z1's gripper into the floor 1 s in and back."""
    h = home_pose(z1)
    path = MinJerkPath(np.array([0.0, 1.0, 2.0]), np.array([h, Z1_GRIPPER_IN_FLOOR, h]))
    return Scenario("excitation", path, h, 2.5, contacts=False)


def test_a_path_into_the_floor_is_found_on_the_path_and_on_its_segment(z1):
    sc = _z1_into_the_floor(z1)
    hit, line = check_plan(z1, sc.reference, sc.duration, home_pose(z1), "excitation")
    assert hit is not None and hit.t is not None and 0.5 < hit.t <= 1.0
    assert any(FLOOR in p for p in hit.pairs) and "collides at t =" in line
    c = checker_for(z1, home_pose(z1))
    assert c.first_on_segment(home_pose(z1), hit.q) is not None
    assert c.first_on_segment(home_pose(z1), home_pose(z1)) is None


def test_the_floor_distance_of_a_mesh_is_its_convex_hulls(z1):
    """The floor is checked against each mesh's convex hull (100 times faster than coal's
    traversal of the Z1's gripper mesh): the same distance, at random poses near home."""
    import coal

    c = checker_for(z1, home_pose(z1))
    g, gd = c._geom, c._gdata
    floor = coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)
    meshes = [
        i for i, o in enumerate(g.geometryObjects) if isinstance(o.geometry, coal.BVHModelBase)
    ]
    assert len(meshes) == 2  # the gripper's stator and mover
    rng = np.random.default_rng(1)
    seen = [0, 0]
    for _ in range(8):
        q = home_pose(z1) + rng.uniform(-0.3, 0.3, z1.n)
        pin.updateGeometryPlacements(z1.model, c._data, g, gd, q)
        for i in meshes:
            M = gd.oMg[i]
            T = coal.Transform3s(M.rotation, M.translation)
            d = []
            for geo in (g.geometryObjects[i].geometry, g.geometryObjects[i].geometry.convex):
                res = coal.DistanceResult()
                coal.distance(geo, T, floor, coal.Transform3s(), coal.DistanceRequest(), res)
                d.append(res.min_distance)
            if d[0] > 0:  # apart: the same distance
                assert d[1] == pytest.approx(d[0], abs=1e-6)
                seen[0] += 1
            else:  # touching (their penetration depths differ): both say so
                assert d[1] <= 0
                seen[1] += 1
    assert min(seen) > 0  # both cases compared


def test_the_clear_range_stops_short_of_the_first_contact(z1):
    """Joint 2 of the Z1 from home: the range's ends are clear, and a step past the back-off
    collides (the gripper reaches the floor)."""
    c = checker_for(z1, home_pose(z1))
    h = home_pose(z1)
    lo, hi = z1.q_lower[1] + 0.05, min(z1.q_upper[1] - 0.05, h[1] + 1.0)
    a, b = c.clear_range(h, 1, lo, hi)
    assert a <= h[1] <= b and b < hi  # clipped toward the floor
    for x in (a, b):
        q = h.copy()
        q[1] = x
        assert c.colliding(q) == ()
    q = h.copy()
    q[1] = b + CLEAR_BACK_OFF + CHECK_STEP_RAD
    assert c.colliding(q) != ()


def test_the_joints_that_drive_a_pair():
    panda = SeaRobot.from_yaml("panda", calibrated=False)
    names = panda.joint_names
    got = [names[j] for j in driving_joints(panda, ("panda_link5", "panda_link7"))]
    assert got == ["panda_joint6", "panda_joint7"]
    got = [names[j] for j in driving_joints(panda, ("panda_link3", FLOOR))]
    assert got == ["panda_joint1", "panda_joint2", "panda_joint3"]


@pytest.mark.parametrize("name", ["z1", "panda"])
def test_the_designed_runs_are_clear(name):
    """Every run the commands plan on the Z1 and the Panda is clear of self-collision and
    the floor (before: the Z1's excitation, calibration, calibration-arm and stiffness runs
    put its gripper on the floor; the Panda's calibration-arm path its hand into link 1). The
    optimised excitation is checked with a short optimisation (its clearing is the same)."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    h = home_pose(robot)
    runs = {k: SCENARIOS[k](robot) for k in ("excitation", "calibration", "calibration-arm")}
    runs["calibration-arm (random)"] = SCENARIOS["calibration-arm"](robot, design="random")
    runs["stiffness"] = identification_runs.stiffness_steps(robot)[0]
    runs["excite"] = optimize_excitation(robot, maxiter=1).scenario()
    for what, sc in runs.items():
        hit, line = check_plan(robot, sc.reference, sc.duration, h, what)
        assert hit is None, line
    if name == "z1":  # what was done about it, said in the scenarios' info
        assert "centre moved" in runs["excitation"].info["collisions"]
        assert set(runs["calibration"].info["clipped"]) == {"joint2", "joint3"}
        assert "centre moved" in runs["excite"].info["collisions"]


def test_rig_run_refuses_a_colliding_plan_on_a_device_and_warns_in_simulation(
    tmp_path, capsys, monkeypatch
):
    """Before the device is touched: an excitation that collides (the designed ones are
    clear: one made to collide) makes `rig run` on a UDP device exit 2 naming it (nothing is
    connected: the port is never opened)."""
    monkeypatch.setitem(SCENARIOS, "excitation", _z1_into_the_floor)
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


def test_the_main_job_names_a_colliding_run(z1):
    from sea_multilink.experiments.main_job import collision_lines

    lines = collision_lines(z1, {"excitation": _z1_into_the_floor(z1)})
    assert len(lines) == 1 and lines[0].startswith("WARNING: the excitation run collides at t =")
    arm3 = SeaRobot.from_yaml("arm3", calibrated=False)
    assert collision_lines(arm3, {"excitation": SCENARIOS["excitation"](arm3)}) == []
