"""Unit and convention mistakes in a log, caught before they silently skew every estimate.

Three mistakes pass every format check and ruin a result (measured on the paper's rig): angles
in degrees (q = 23.9 "rad": DE off by ~148 N·m), accelerations in g (DE off by 4.5 N·m, a
calibration 2000 times worse), and a wrapping encoder (a jump of 2π: DE off by K·2π for the
rest of the log). :func:`check_units` finds them by what the physics allows:

- an accelerometer reads the specific force, about |g| = 9.81 m/s² at rest: a median magnitude
  between :data:`G_RATIO` of it says the column is in g;
- a joint angle beyond its URDF limits (by :func:`~sea_multilink.inputs.gating.limit_margin`)
  on more than :data:`DEGREE_FRACTION` of the ticks, and within them once divided by
  180/π = 57.3, is in degrees;
- a one-tick change of an encoder within :func:`wrap_tolerance` of ±2π is a wrap (no joint
  turns a full revolution in one tick): refused, or removed with ``unwrap`` (each reported).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from sea_multilink.errors import InputError
from sea_multilink.inputs.gating import GateLimits, limit_margin
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot

#: Median accelerometer magnitude / |g| in this range: the column is in g, not m/s².
G_RATIO = (0.05, 0.25)
#: Fraction of ticks beyond the limits above which a column is examined for degrees.
DEGREE_FRACTION = 0.05
DEG = 180.0 / math.pi


def wrap_tolerance(speed: float, dt: float) -> float:
    """|Δ - 2π| [rad] under which a one-tick change counts as a wrap: what the joint can move
    in a tick (``speed`` [rad/s]) plus 0.1 rad, at most π/2."""
    return min(math.pi / 2, (speed * dt if math.isfinite(speed) else 0.0) + 0.1)


@dataclass(frozen=True)
class Wrap:
    """An encoder wrap: ``column`` jumps by ``jump`` [rad] (about ±2π) at ``tick``."""

    column: str
    tick: int
    time: float
    jump: float

    def __str__(self) -> str:
        return (
            f"{self.column} jumps by {self.jump:+.4f} rad at t = {self.time:.4f} s "
            f"(line {self.tick + 2})"
        )


def unit_mistakes(robot: SeaRobot, log: SeaLog) -> list[str]:
    """One message per column that looks like it is in the wrong unit (naming the unit)."""
    problems = []
    g = float(np.linalg.norm(robot.config.gravity)) or 9.81
    for s, name in enumerate(log.sensor_names):
        a = log.acc[:, s, :]
        full = np.isfinite(a).all(axis=1)
        if full.sum() < 10:
            continue
        with np.errstate(over="ignore"):
            mag = float(np.median(np.linalg.norm(a[full], axis=1)))
        if G_RATIO[0] * g <= mag <= G_RATIO[1] * g:
            problems.append(
                f"acc.{name}.x/y/z: the median magnitude is {mag:.3g} where about {g:.3g} "
                f"m/s² is expected (gravity at rest): the columns look like they are in g; "
                "multiply them by 9.80665 to give m/s²"
            )
    lo = np.where(robot.q_lower > -1e10, robot.q_lower, -np.inf)
    hi = np.where(robot.q_upper < 1e10, robot.q_upper, np.inf)
    margin = limit_margin(lo, hi)
    for group, x in (("q", log.q), ("theta", log.theta)):
        for j, joint in enumerate(log.joint_names):
            if not math.isfinite(margin[j]):
                continue
            col = x[:, j]
            beyond = (col < lo[j] - margin[j]) | (col > hi[j] + margin[j])
            if beyond.mean() <= DEGREE_FRACTION:
                continue
            scaled = col[beyond] / DEG
            if np.all((scaled >= lo[j] - margin[j]) & (scaled <= hi[j] + margin[j])):
                problems.append(
                    f"{group}.{joint}: {100 * beyond.mean():.0f} % of the samples are beyond "
                    f"the URDF limits [{lo[j]:.4g}, {hi[j]:.4g}] rad (up to "
                    f"{float(np.max(np.abs(col))):.4g}) but within them once divided by 57.3: "
                    "the column looks like it is in degrees; convert it to radians"
                )
    return problems


def find_wraps(robot: SeaRobot, log: SeaLog) -> list[Wrap]:
    """Every one-tick jump of about ±2π in q.* and theta.*, in time order."""
    if log.n_ticks < 2:
        return []
    speed = GateLimits.from_robot(robot).speed
    dt = np.diff(log.t)
    wraps = []
    for group, x in (("q", log.q), ("theta", log.theta)):
        d = np.diff(x, axis=0)
        for j, joint in enumerate(log.joint_names):
            tol = wrap_tolerance(float(speed[j]), float(dt.max()))
            hits = np.flatnonzero(np.abs(np.abs(d[:, j]) - 2 * math.pi) < tol)
            wraps += [
                Wrap(f"{group}.{joint}", int(k + 1), float(log.t[k + 1]), float(d[k, j]))
                for k in hits
            ]
    return sorted(wraps, key=lambda w: (w.tick, w.column))


def unwrap(log: SeaLog, wraps: list[Wrap]) -> SeaLog:
    """The log with each wrap removed: from its tick on, the column is shifted by -2π·round."""
    q, theta = log.q.copy(), log.theta.copy()
    for w in wraps:
        group, joint = w.column.split(".", 1)
        x = q if group == "q" else theta
        x[w.tick :, log.joint_index(joint)] -= 2 * math.pi * round(w.jump / (2 * math.pi))
    return dataclasses.replace(log, q=q, theta=theta)


def check_units(
    robot: SeaRobot, log: SeaLog, file: str, *, unwrap_jumps: bool = False
) -> tuple[SeaLog, list[Wrap]]:
    """Refuse a log with a unit mistake; refuse its wraps, or remove them with ``unwrap_jumps``.

    Returns the (possibly unwrapped) log and the wraps removed. Raises InputError naming the
    file, the columns and the likely unit.
    """
    wraps = find_wraps(robot, log)  # first: a wrapped angle is also beyond the limits
    if wraps and not unwrap_jumps:
        shown = "; ".join(str(w) for w in wraps[:5])
        more = f" ({len(wraps)} in all)" if len(wraps) > 5 else ""
        raise InputError(
            f"{file}: encoder wrap: {shown}{more}. No joint turns 2π in one tick: the encoder "
            "wrapped; give --unwrap to remove each jump"
        )
    out = unwrap(log, wraps) if wraps else log
    problems = unit_mistakes(robot, out)
    if problems:
        raise InputError(f"{file}: " + "; ".join(problems))
    return out, wraps
