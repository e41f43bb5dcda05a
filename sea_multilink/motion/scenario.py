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
