"""Collision checks of a planned motion against the URDF's collision geometry.

A run a real arm follows (the excitation, the calibration swings, the whole-arm calibration
path, the stiffness holds from tilted poses) must not drive a link into another link or into
the surface the robot stands on. Joint limits do not prevent either: the bundled Panda's
designed whole-arm calibration path brings its hand into link 1 at 7.5 s, the Z1's and the
UR5's excitation and calibration runs their grippers and wrists into the surface they stand on
(docs/identification.md, "Collisions").

:class:`CollisionChecker` loads the URDF's ``<collision>`` elements (Pinocchio's
``buildGeomFromUrdf``, meshes found as the viewer finds them:
:func:`sea_multilink.robot.urdf.package_roots`) and adds the floor, the plane z = 0 of the base
frame (the robot stands on it). Two pieces of geometry are checked against each other (coal's
``computeCollisions`` with a security margin, default :data:`DEFAULT_MARGIN`) unless:

- they belong to the same joint's body or to a parent and its child (adjacent links touch at
  their joint by construction);
- they are within the margin of each other at the home pose already (a CAD export's
  overlapping housings; the floor under the first link): the robot is there when a run starts,
  so that contact is the geometry's, not the motion's. Such pairs are reported
  (:attr:`CollisionChecker.allowed`).

The floor is checked against each mesh's convex hull (the nearest point of a set to a
half-space is one of its hull's, so the distance is the same; coal's mesh-against-half-space
test visits every triangle: 100 ms for the Z1's gripper, against 0.1 ms).

A URDF without collision geometry (the bundled arm3, tilt3, rig) or whose meshes cannot be
found is not checked, and :attr:`CollisionChecker.reason` says why; callers print it.

Where it is used: the designs are clear by construction. The calibration swings and the
stiffness sweeps stop short of the first contact (:meth:`CollisionChecker.clear_range`), the
stiffness run's tilted poses and the whole-arm calibration path's poses are chosen among
those whose moves are clear (:meth:`CollisionChecker.first_on_segment`), and a Fourier
excitation is moved to a clear centre, else swung less (:mod:`.clear_fourier`).
``simulate``, ``excite`` and ``rig run`` still check the run they plan (:func:`check_plan`)
and say so when it collides (a trajectory given by hand, or a robot no clear design was found
for), and ``rig run`` on a device refuses it: docs/identification.md, "Collisions".
"""

from __future__ import annotations

import itertools
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.errors import ConfigError
from sea_multilink.robot import SeaRobot
from sea_multilink.robot.urdf import package_roots

FloatArray = NDArray[np.float64]

#: Security margin [m]: two pieces of geometry closer than this count as a collision (the URDF's
#: collision meshes are usually a little larger than the links; this covers tracking error).
DEFAULT_MARGIN = 0.01
#: Largest joint-space step [rad] between the poses checked along a path (per joint: a point
#: 0.5 m from the axis moves 1 cm per step, the margin; a collision shallower than that between
#: two checks of an arm longer than that can be missed).
CHECK_STEP_RAD = 0.02
#: How far short of the first colliding angle [rad] :meth:`CollisionChecker.clear_range` stops
#: (a point 0.5 m from the axis: 2.5 cm, beyond the margin).
CLEAR_BACK_OFF = 0.05
FLOOR = "floor (z = 0 of the base)"

Pair = tuple[str, str]


@dataclass(frozen=True)
class Collision:
    """A pose of a planned motion at which ``pairs`` (link names) come within the margin."""

    q: FloatArray
    pairs: tuple[Pair, ...]
    t: float | None = None  # [s], where the path has a time

    def __str__(self) -> str:
        what = "; ".join(f"{a} and {b}" for a, b in self.pairs)
        at = f"at t = {self.t:.2f} s " if self.t is not None else ""
        return f"{at}{what} (q = {np.round(self.q, 3).tolist()} rad)"


class CollisionChecker:
    """Self-collision and floor checks of poses of ``robot`` (module docstring).

    Attributes:
        margin: [m].
        reason: why nothing is checked (None when it checks).
        allowed: the pairs within the margin at the home pose, left out.
        pairs: how many pairs are checked.
    """

    def __init__(self, robot: SeaRobot, home: FloatArray, margin: float = DEFAULT_MARGIN):
        self.margin = float(margin)
        self.reason: str | None = None
        self.allowed: tuple[Pair, ...] = ()
        self.pairs = 0
        self._model = robot.model
        self._data = robot.model.createData()
        try:
            geom = robot.geometry_model(
                pin.GeometryType.COLLISION, [str(p) for p in package_roots(robot.urdf_path)]
            )
        except ConfigError as e:
            self.reason = f"its collision geometry cannot be loaded ({e})"
            return
        if geom.ngeoms == 0:
            self.reason = f"its URDF ({robot.urdf_path.name}) has no <collision> geometry"
            return
        import coal  # Pinocchio's collision library (a dependency of the pin package)

        # the floor against a mesh: against its convex hull, the same distance (a half-space's
        # nearest point of a set is one of its hull's) at 0.1 ms instead of coal's 100 ms
        # traversal of every triangle of the Z1's gripper (tests/test_collisions.py)
        against_floor = {}
        for i in range(geom.ngeoms):
            o = geom.geometryObjects[i]
            if o.parentJoint == 0:
                continue
            if isinstance(o.geometry, coal.BVHModelBase):
                o.geometry.buildConvexHull(False, "Qt")
                against_floor[i] = geom.addGeometryObject(
                    pin.GeometryObject(
                        f"{o.name} (convex hull)", o.parentJoint, o.parentFrame, o.placement,
                        o.geometry.convex,
                    )
                )  # fmt: skip
            else:
                against_floor[i] = i
        hulls = {h for i, h in against_floor.items() if h != i}
        floor = geom.addGeometryObject(
            pin.GeometryObject(
                FLOOR, 0, 0, pin.SE3.Identity(), coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)
            )
        )
        parents = self._model.parents
        for a in against_floor.values():  # every moving body against the floor
            geom.addCollisionPair(pin.CollisionPair(a, floor))
        for a, b in itertools.combinations(sorted(set(range(floor)) - hulls), 2):
            ja, jb = geom.geometryObjects[a].parentJoint, geom.geometryObjects[b].parentJoint
            if ja == jb or parents[ja] == jb or parents[jb] == ja:
                continue  # one body, or a parent and its child
            geom.addCollisionPair(pin.CollisionPair(a, b))
        self._geom = geom
        self._names = [
            FLOOR if i == floor else str(self._model.frames[o.parentFrame].name)
            for i, o in enumerate(geom.geometryObjects)
        ]
        self._gdata = self._new_data()
        at_home = self._hits(np.asarray(home, float))
        keep = [p for k, p in enumerate(geom.collisionPairs) if k not in at_home]
        self.allowed = tuple(self._pair(geom.collisionPairs[k]) for k in at_home)
        geom.removeAllCollisionPairs()
        for p in keep:
            geom.addCollisionPair(p)
        self._gdata = self._new_data()
        self.pairs = len(keep)

    def _new_data(self) -> pin.GeometryData:
        gd = self._geom.createData()
        for req in gd.collisionRequests:
            req.security_margin = self.margin
        return gd

    def _pair(self, p: pin.CollisionPair) -> Pair:
        return (self._names[p.first], self._names[p.second])

    def _hits(self, q: FloatArray) -> list[int]:
        pin.computeCollisions(self._model, self._data, self._geom, self._gdata, q, False)
        return [k for k, r in enumerate(self._gdata.collisionResults) if r.isCollision()]

    @property
    def checks(self) -> bool:
        return self.reason is None

    def describe(self) -> str:
        """What a planned run's check covers, for its metadata and the console."""
        if not self.checks:
            return f"not checked for collisions: {self.reason}"
        allowed = f"; {len(self.allowed)} pairs in contact at home left out" if self.allowed else ""
        return (
            f"clear of collisions ({self.pairs} pairs of the URDF's collision geometry and the "
            f"floor, margin {self.margin:g} m{allowed})"
        )

    def colliding(self, q: FloatArray) -> tuple[Pair, ...]:
        """The pairs (link names) within the margin at pose q [rad] (n,)."""
        if not self.checks:
            return ()
        return tuple(self._pair(self._geom.collisionPairs[k]) for k in self._hits(q))

    def first_on_segment(self, a: FloatArray, b: FloatArray) -> Collision | None:
        """The first pose within the margin on the straight joint-space line from a to b
        (both included), checked every :data:`CHECK_STEP_RAD` of the largest joint step."""
        if not self.checks:
            return None
        steps = max(1, int(np.ceil(np.max(np.abs(b - a)) / CHECK_STEP_RAD)))
        # coarse to fine (the ends, the middle, the quarters, ...): a colliding segment is
        # found after a few checks; a clear one needs them all
        order = sorted(range(steps + 1), key=lambda i: _bit_reversed_rank(i, steps))
        for i in order:
            q = a + (i / steps) * (b - a)
            hit = self.colliding(q)
            if hit:
                return Collision(q, hit)
        return None

    def clear_range(
        self, q: FloatArray, j: int, lo: float, hi: float, back_off: float = CLEAR_BACK_OFF
    ) -> tuple[float, float]:
        """The angles [a, b] ⊆ [lo, hi] [rad] that joint j reaches from pose q, the others held,
        without a collision: searched outward from q[j] every :data:`CHECK_STEP_RAD` to the first
        pose within the margin on each side, ``back_off`` [rad] short of it (a swing or hold
        that stops there stays clear when the link overshoots its reference a little). (q[j],
        q[j]) when q itself collides; (lo, hi) when nothing is checked."""
        q = np.asarray(q, float)
        if not self.checks:
            return lo, hi
        if self.colliding(q):
            return float(q[j]), float(q[j])
        ends = []
        for end in (lo, hi):
            steps = max(1, int(np.ceil(abs(end - q[j]) / CHECK_STEP_RAD)))
            reach = float(end)
            for i in range(1, steps + 1):
                x = q.copy()
                x[j] = q[j] + (i / steps) * (end - q[j])
                if self.colliding(x):
                    last = q[j] + ((i - 1) / steps) * (end - q[j])
                    toward = np.sign(end - q[j])
                    # back off from the last clear angle, never past q[j]
                    reach = float(
                        max(last - back_off, q[j]) if toward > 0 else min(last + back_off, q[j])
                    )
                    break
            ends.append(reach)
        return ends[0], ends[1]

    def first_on_path(
        self, reference: Callable[[float], FloatArray], duration: float
    ) -> Collision | None:
        """The first pose within the margin of the path ``reference(t)``, t in [0, duration]
        [s]: sampled every 1 ms, checked at the samples at which some joint has moved
        :data:`CHECK_STEP_RAD` since the last check (and at least every 0.2 s)."""
        if not self.checks:
            return None
        t = np.arange(0.0, duration + 1e-3, 1e-3)
        # copied: a path may return one buffer it overwrites (MinJerkPath does)
        qs = np.array([np.array(reference(float(x)), dtype=float) for x in t])
        k = 0
        while True:
            hit = self.colliding(qs[k])
            if hit:
                return Collision(qs[k], hit, float(t[k]))
            if k == len(t) - 1:
                return None
            ahead = np.max(np.abs(qs[k + 1 : k + 201] - qs[k]), axis=1)
            far = np.flatnonzero(ahead > CHECK_STEP_RAD)
            k = k + max(int(far[0]), 1) if far.size else min(k + len(ahead), len(t) - 1)


def _bit_reversed_rank(i: int, steps: int) -> tuple[int, int]:
    """Sort key of sample i of 0..steps: the ends first, then by the coarsest binary
    subdivision that holds it (the middle, then the quarters, ...)."""
    if i in (0, steps):
        return (0, i)
    level, width = 1, steps / 2
    while width >= 1 and abs(i / width - round(i / width)) > 1e-9:
        level, width = level + 1, width / 2
    return (level, i)


_CHECKERS: weakref.WeakKeyDictionary[SeaRobot, dict[tuple[float, ...], CollisionChecker]] = (
    weakref.WeakKeyDictionary()
)


def checker_for(robot: SeaRobot, home: FloatArray) -> CollisionChecker:
    """The robot's :class:`CollisionChecker` for ``home`` (built once per robot and home: the
    meshes take 0.1-1 s to load)."""
    per_robot = _CHECKERS.setdefault(robot, {})
    key = tuple(np.round(np.asarray(home, float), 12))
    if key not in per_robot:
        per_robot[key] = CollisionChecker(robot, np.asarray(home, float))
    return per_robot[key]


def check_plan(
    robot: SeaRobot,
    reference: Callable[[float], FloatArray],
    duration: float,
    home: FloatArray,
    what: str,
) -> tuple[Collision | None, str]:
    """The planned run ``reference(t)`` [rad], t in [0, duration] [s], checked: its first
    collision (None: clear, or not checkable) and a sentence for the console saying which."""
    checker = checker_for(robot, home)
    if not checker.checks:
        return None, f"{what}: {checker.describe()}"
    hit = checker.first_on_path(reference, duration)
    if hit is None:
        return None, f"{what}: {checker.describe()}"
    return hit, (
        f"{what} collides {hit} (the URDF's collision geometry and the floor z = 0 of the "
        f"base, margin {checker.margin * 100:g} cm): a real arm following it would hit itself "
        "or the surface it stands on (docs/identification.md, 'Collisions')"
    )
