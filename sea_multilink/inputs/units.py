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
from numpy.typing import NDArray

from sea_multilink.errors import InputError
from sea_multilink.inputs.direction import direction_mistakes
from sea_multilink.inputs.gating import GateLimits, limit_margin
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot

#: Median accelerometer magnitude / |g| in this range: the column is in g, not m/s².
G_RATIO = (0.05, 0.25)
#: Fraction of ticks beyond the limits above which a column is examined for degrees.
DEGREE_FRACTION = 0.05
DEG = 180.0 / math.pi
FloatArray = NDArray[np.float64]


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
    for j in range(len(log.joint_names)):
        q_problem = _scale_mistake(robot, "q", j, log.q[:, j], lo[j], hi[j], margin[j])
        if q_problem:
            problems.append(q_problem)
        theta_problem = None if q_problem else theta_mistake(robot, log, j)
        theta_problem = theta_problem or _scale_mistake(
            robot, "theta", j, log.theta[:, j], lo[j], hi[j], margin[j]
        )
        if theta_problem:
            problems.append(theta_problem)
    return problems


def _counts_per_radian(robot: SeaRobot, group: str, j: int) -> tuple[float, str]:
    """Encoder counts per radian of the column and how: 2^bits / 2π for q (link encoder),
    2^bits · N / 2π for θ (the motor encoder counts before the gear)."""
    joint = robot.config.joints[j]
    if group == "q":
        bits = joint.link_encoder_bits
        return 2**bits / (2 * math.pi), f"2^{bits}/2π (link_encoder_bits = {bits})"
    bits, N = joint.motor_encoder_bits, joint.gear_ratio
    return 2**bits * N / (2 * math.pi), (
        f"2^{bits}·{N:g}/2π (motor_encoder_bits = {bits}, counted before the gear_ratio {N:g})"
    )


def _scale_mistake(
    robot: SeaRobot, group: str, j: int, col: FloatArray, lo: float, hi: float, margin: float
) -> str | None:
    """Encoder counts, a reversed sign or degrees in a q or θ column: beyond the URDF limits on
    more than DEGREE_FRACTION of the ticks, and within them once scaled back (the message says
    how). A negated column is tried before degrees: on a joint with one-sided limits (the
    Panda's joint 4, [-3.07, -0.07] rad) a negated column also fits once divided by 57.3, but
    every one of its samples fits once negated."""
    if not math.isfinite(margin):
        return None
    joint = robot.joint_names[j]
    col = col[np.isfinite(col)]
    beyond = (col < lo - margin) | (col > hi + margin)
    if col.size == 0 or beyond.mean() <= DEGREE_FRACTION:
        return None
    big = float(np.max(np.abs(col)))
    where = (
        f"{100 * beyond.mean():.0f} % of the samples are beyond the URDF limits "
        f"[{lo:.4g}, {hi:.4g}] rad (up to {big:.6g})"
    )

    def fits(scale: float) -> bool:
        scaled = col[beyond] / scale
        return bool(np.all((scaled >= lo - margin) & (scaled <= hi + margin)))

    if np.all(col == np.round(col)):  # whole numbers only: an encoder's counts
        per_rad, how = _counts_per_radian(robot, group, j)
        if fits(per_rad):
            return (
                f"{group}.{joint} looks like encoder counts (integer values; {where}, far "
                f"beyond the limits): divide it by {how} = {per_rad:.6g} to give radians"
            )
        return (
            f"{group}.{joint} looks like encoder counts (integer values; {where}, far beyond "
            f"the limits), and not of the configured encoder ({how} = {per_rad:.6g} counts/rad "
            "leaves them beyond the limits): divide it by its counts per revolution / 2π"
        )
    if np.all((-col >= lo - margin) & (-col <= hi + margin)):  # before degrees: radians-sized
        return (
            f"{group}.{joint}: {where} but within them once negated: the encoder counts the "
            f"other way; negate {group}.{joint}"
        )
    if fits(DEG):
        return (
            f"{group}.{joint}: {where} but within them once divided by 57.3: the column looks "
            "like it is in degrees; convert it to radians"
        )
    return None


def theta_mistake(robot: SeaRobot, log: SeaLog, j: int) -> str | None:
    """θ that is not the link-side motor angle though q is fine: θ - q is the spring's
    deflection τ/K, which the torque limit bounds (|τ| ≤ torque_limit: the median |θ - q| is
    at most torque_limit / K, and its 1-99 % spread at most twice that, which a swing of a
    joint far from q = 0 exceeds with θ negated); beyond either bound, -θ (a motor encoder
    counting the other way) or θ / N (the motor-side angle, not divided by the gear ratio N)
    within both says which. None when
    θ - q is within the bound, or neither explains it (the other checks speak then)."""
    q, theta = log.q[:, j], log.theta[:, j]
    ok = np.isfinite(q) & np.isfinite(theta)
    if ok.sum() < 10:
        return None
    q, theta = q[ok], theta[ok]
    bound = float(robot.torque_limit[j] / robot.K[j])

    def deflection(x: FloatArray) -> tuple[float, float]:
        """median |x - q| and the 1-99 % spread of x - q [rad] (robust: a glitch is gating's)."""
        d = x - q
        lo, hi = np.percentile(d, [1, 99])
        return float(np.median(np.abs(d))), float(hi - lo)

    def within(m_s: tuple[float, float]) -> bool:  # |τ| ≤ limit: |d| ≤ bound, spread ≤ 2 bound
        return m_s[0] <= bound and m_s[1] <= 2 * bound

    logged = deflection(theta)
    if within(logged):
        return None
    joint, N = robot.joint_names[j], float(robot.gear_ratio[j])
    head = (
        f"theta.{joint} - q.{joint} is {logged[0]:.4g} rad (median of |θ - q|) and spreads over "
        f"{logged[1]:.4g} rad (1-99 %) where the spring deflects at most torque_limit / K = "
        f"{bound:.4g} rad either way"
    )
    for x, what in (
        (-theta, "negated: the motor encoder counts the other way from the link encoder; "
         f"negate theta.{joint}"),
        (theta / N, f"divided by the gear_ratio {N:g}: theta.{joint} looks like the motor-side "
         f"angle; log θ at the link side (divide it by {N:g})"),
        (-theta / N, f"negated and divided by the gear_ratio {N:g}: theta.{joint} looks like "
         f"the motor-side angle counted the other way; divide it by -{N:g}"),
    ):  # fmt: skip
        d = deflection(x)
        if within(d):
            return f"{head}; {d[0]:.4g} rad and {d[1]:.4g} rad once {what}"
    return None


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
    robot: SeaRobot,
    log: SeaLog,
    file: str,
    *,
    unwrap_jumps: bool = False,
    notes: list[str] | None = None,
) -> tuple[SeaLog, list[Wrap]]:
    """Refuse a log with a unit mistake or a reversed encoder; refuse its wraps, or remove
    them with ``unwrap_jumps``.

    Returns the (possibly unwrapped) log and the wraps removed; ``notes``, if given, receives
    what the direction check could not test (:func:`~.direction.direction_mistakes`). Raises
    InputError naming the file, the columns and the likely unit or sign.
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
    if problems:  # the direction test needs angles in radians
        raise InputError(f"{file}: " + "; ".join(problems))
    problems, untested = direction_mistakes(robot, out)
    if notes is not None:
        notes += untested
    if problems:
        raise InputError(f"{file}: " + "; ".join(problems))
    return out, wraps
