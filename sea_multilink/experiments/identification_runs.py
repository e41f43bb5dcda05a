"""Simulator runs for identification: static torque steps (stiffness) and an excitation
trajectory (link and motor dynamics), both contact-free (τ_ext = 0).

- :func:`stiffness_steps`: each joint in turn is moved to poses where gravity loads it with
  torques of different sizes and directions and held there, every pose reached once from
  below and once from above (the motor's static friction then shows as a hysteresis of
  ±f_c that :mod:`sea_multilink.identification.stiffness` fits and removes).
- :func:`run_excitation`: drive an :class:`~sea_multilink.identification.excitation.Excitation`
  (optimised Fourier series) under the motor-side PD.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import InputError
from sea_multilink.experiments.scenarios import Scenario, home_pose, run_scenario
from sea_multilink.experiments.trajectory import MinJerkPath
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import SimulationResult

FloatArray = NDArray[np.float64]


def stiffness_steps(
    robot: SeaRobot,
    *,
    joint: str | None = None,
    poses: int = 9,
    amplitude: float = 1.2,
    move_s: float = 0.5,
    hold_s: float = 1.2,
) -> tuple[Scenario, list[tuple[float, float]]]:
    """Poses of the static stiffness run and the hold intervals (dither on).

    Joint ``joint`` (default: each in turn) visits ``poses`` angles evenly spread over
    home ± ``amplitude`` [rad] (clipped to its limits) going up, then the same angles going
    down (so every torque is reached from both sides and the friction's hysteresis can be
    fitted), ``move_s`` [s] moves and ``hold_s`` [s] holds; the other joints stay at the
    home pose."""
    q_home = home_pose(robot)
    names = list(robot.joint_names) if joint is None else [joint]
    for name in names:
        if name not in robot.joint_names:
            raise InputError(
                f"joint '{name}' is not an SEA joint; SEA joints are {list(robot.joint_names)}"
            )
    times, points, holds, t = [0.0], [q_home.copy()], [], 0.5
    times.append(t)
    points.append(q_home.copy())
    for name in names:
        j = robot.joint_names.index(name)
        lo, hi = robot.q_lower[j] + 0.05, robot.q_upper[j] - 0.05
        up = np.linspace(-amplitude, amplitude, poses)
        for x in np.concatenate([up, up[-2::-1]]):
            q = q_home.copy()
            q[j] = np.clip(q_home[j] + x, lo, hi)
            t += move_s
            times.append(t)
            points.append(q)
            holds.append((t + 0.2 * hold_s, t + hold_s))
            t += hold_s
            times.append(t)
            points.append(q)
    duration = t + 0.2
    sc = Scenario(
        "stiffness",
        MinJerkPath(np.array(times), np.array(points)),
        q_home,
        duration,
        contacts=False,
        info={"joints": names, "holds": holds},
    )
    return sc, holds


def run_stiffness(
    robot: SeaRobot,
    *,
    joint: str | None = None,
    seed: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    **kw: float,
) -> SimulationResult:
    """Simulate :func:`stiffness_steps` under the motor-side PD (contact-free)."""
    sc, _ = stiffness_steps(robot, joint=joint, **kw)  # type: ignore[arg-type]
    return run_scenario(robot, sc, seed=seed, progress=progress)


def run_excitation(
    robot: SeaRobot,
    scenario: Scenario,
    *,
    seed: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimulationResult:
    """Simulate an excitation scenario (from :func:`excitation_scenario`) under the PD."""
    return run_scenario(robot, scenario, seed=seed, progress=progress)
