"""What a run follows: a reference motion with its start pose and planned stages
(:class:`Scenario`), and the robot's home pose. Below the simulator, identification and the
experiments, so that each can plan motions without importing the others."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Scenario:
    """What to run: reference q_d(t), initial pose, duration, plates, planned stage times."""

    name: str
    reference: Callable[[float], FloatArray]
    q0: FloatArray
    duration: float
    contacts: bool
    stages: tuple[tuple[float, float], ...] = ()
    info: dict[str, object] = field(default_factory=dict)


def home_pose(robot: SeaRobot, margin: float = 0.05) -> FloatArray:
    """The config's ``home`` pose (in the config's joint order; SeaRobot refuses one outside
    the joint limits), else q = 0 moved ``margin`` [rad] inside the limits of a joint whose
    range does not contain 0."""
    cfg = robot.config
    if cfg.home is not None:  # one per joint: checked by the config's schema
        q = np.zeros(robot.n)
        for name, value in zip((j.name for j in cfg.joints), cfg.home, strict=True):
            q[robot.joint_names.index(name)] = value
        return q
    return np.clip(np.zeros(robot.n), robot.q_lower + margin, robot.q_upper - margin)


def pose_with_room(
    robot: SeaRobot,
    q: FloatArray,
    *,
    margin: float = 0.1,
    fraction: float = 0.1,
    max_room: float = 1.5,
) -> FloatArray:
    """``q`` [rad] moved, joint by joint, just far enough inside the joint limits that each
    joint can swing by min(``max_room``, ``fraction`` x its range) [rad] either way and still
    stay ``margin`` [rad] inside them: the centre of an excitation. A home pose that sits at a
    limit (as one moved inside a range that does not contain 0 does: Talos' elbow, range
    [-2.36, 0]) leaves an excitation centred there no room on that side. A joint whose range is
    too short for that is put at the middle of its range."""
    lower, upper = robot.q_lower, robot.q_upper
    room = np.minimum(max_room, fraction * (upper - lower))
    lo, hi = lower + margin + room, upper - margin - room
    middle = np.where(np.isfinite(lower + upper), 0.5 * (lower + upper), 0.0)
    return np.where(lo <= hi, np.clip(np.asarray(q, float), lo, hi), middle)
