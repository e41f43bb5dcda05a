"""A Fourier excitation made clear of collisions: its centre moved, else the joints that drive
the colliding links swung less (the ``excitation`` scenario and ``excite``'s optimised one).

A Fourier excitation is q(t) = q0 + Δq(t) (:class:`~sea_multilink.motion.trajectory.
FourierTrajectory`): its shape Δq(t) does not depend on the centre q0, and scaling joint j's
coefficients scales Δq_j(t). Around a home pose whose tool points down a few centimetres
above the surface (the bundled UR5 and Z1, whose seven-stage press a table there), every
excitation of useful amplitude reaches the surface; scaling the whole motion down until it
clears it left the Z1 0.17 of its amplitude, too little to identify anything. So, first,
the centre moves: among seeded random centres at growing distances within the joint limits
(the shape shifted must stay ``margin`` inside them), the one nearest the old centre (in the
largest joint offset) at which the whole path (:func:`path_poses`) is clear, or, given a
score (``excite``'s: the regressor's condition number there), the best of the first few clear
ones. Only when no candidate
centre is clear are the coefficients of the joints that drive the links of the most frequent
collision (the joints between the two links, or every joint that carries a link that meets
the floor) scaled by :data:`SHRINK`, and the centres searched again, at most
:data:`MAX_SHRINKS` times. The result says what was done (:attr:`ClearFourier.note`).
"""

from __future__ import annotations

import collections
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sea_multilink.motion.collisions import CHECK_STEP_RAD, FLOOR, CollisionChecker, Pair
from sea_multilink.motion.trajectory import FourierTrajectory
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

#: Factor of each round's amplitude scaling of the joints that drive a colliding link.
SHRINK = 0.8
#: Rounds of scaling before the excitation is returned as it is (still colliding: the
#: commands that check it say so).
MAX_SHRINKS = 6


@dataclass(frozen=True)
class ClearFourier:
    """The excitation (clear of collisions when ``clear``), the per-joint factors its
    coefficients were scaled by (n,) and a sentence saying what was changed ("" if nothing)."""

    trajectory: FourierTrajectory
    scale: FloatArray
    clear: bool
    note: str


def path_poses(traj: FourierTrajectory, dt: float = 1e-3) -> FloatArray:
    """Δq(t) = q(t) - q0 [rad] (m, n) at the instants of a 1 ms grid at which some joint has
    moved :data:`~sea_multilink.motion.collisions.CHECK_STEP_RAD` since the last one kept
    (the first and last instants included): the poses a collision check visits."""
    t = np.arange(0.0, traj.duration + dt, dt)
    d = np.array([traj(float(x)) for x in t]) - traj.q0
    keep, last = [0], d[0]
    for i in range(1, len(d)):
        if np.max(np.abs(d[i] - last)) >= CHECK_STEP_RAD:
            keep.append(i)
            last = d[i]
    if keep[-1] != len(d) - 1:
        keep.append(len(d) - 1)
    return d[keep]


def _first_hit(checker: CollisionChecker, poses: FloatArray) -> tuple[Pair, ...]:
    """The colliding pairs at a pose of ``poses`` (m, n) (coarse to fine: a colliding path is
    found after a few checks), () if all are clear."""
    m = len(poses)
    stride = 1 << max(0, int(np.ceil(np.log2(max(m, 1)))))
    seen = np.zeros(m, bool)
    while stride >= 1:
        for i in range(0, m, stride):
            if not seen[i]:
                seen[i] = True
                hit = checker.colliding(poses[i])
                if hit:
                    return hit
        stride //= 2
    return ()


def driving_joints(robot: SeaRobot, pair: Pair) -> list[int]:
    """The SEA joints (indices) whose motion moves the two links of ``pair`` relative to
    each other: those between them, or, against the floor, every joint that carries the
    link."""
    model = robot.model

    def supports(link: str) -> set[int]:
        jid = model.frames[model.getFrameId(link)].parentJoint
        return {int(i) for i in model.supports[jid] if i > 0}

    a, b = pair
    ids = supports(b if a == FLOOR else a) if FLOOR in pair else supports(a) ^ supports(b)
    names = {str(model.names[i]) for i in ids}
    return [j for j, name in enumerate(robot.joint_names) if name in names]


def clear_fourier(
    robot: SeaRobot,
    checker: CollisionChecker,
    traj: FourierTrajectory,
    *,
    margin: float = 0.1,
    candidates: int = 200,
    seed: int = 0,
    score: Callable[[FourierTrajectory], float] | None = None,
    keep: int = 6,
) -> ClearFourier:
    """``traj`` moved and, if need be, scaled until clear of collisions (module docstring).

    Args:
        checker: the robot's collision checker (its home pose's). margin: [rad] inside the
            joint limits that the moved path keeps. candidates: centres tried per round.
        score: lower is better (``excite``: the regressor's condition number at the centre);
            given, the best of the first ``keep`` clear centres of the round is taken instead
            of the nearest.
    """
    n = robot.n
    scale = np.ones(n)
    lower = np.where(np.isfinite(robot.q_lower), robot.q_lower, traj.q0 - np.pi)
    upper = np.where(np.isfinite(robot.q_upper), robot.q_upper, traj.q0 + np.pi)
    f0 = float(traj.w[0] / (2 * np.pi))
    rng = np.random.default_rng(seed)
    base = path_poses(traj)
    hits: collections.Counter[Pair] = collections.Counter()
    for _round in range(MAX_SHRINKS + 1):
        shape = base * scale
        lo = np.minimum(lower + margin - shape.min(axis=0), traj.q0)
        hi = np.maximum(upper - margin - shape.max(axis=0), traj.q0)
        # seeded random directions at radii growing from 0.02 rad to the whole box: the
        # nearer the old centre (largest joint offset), the sooner a centre is tried
        radius = np.linspace(0.02, float(np.max(hi - lo)), candidates)[:, None]
        cand = np.clip(traj.q0 + radius * rng.uniform(-1, 1, (candidates, n)), lo, hi)
        cand = cand[np.argsort(np.max(np.abs(cand - traj.q0), axis=1))]
        clear: list[tuple[float, FourierTrajectory]] = []
        for c in [traj.q0, *cand]:
            hit = _first_hit(checker, c + shape)
            if hit:
                hits.update(hit)
                continue
            moved = FourierTrajectory(
                c, traj.a * scale[:, None], traj.b * scale[:, None], f0, traj.ramp,
                traj.duration,
            )  # fmt: skip
            if np.array_equal(c, traj.q0) and not np.any(scale < 1):
                return ClearFourier(traj, scale, True, "")  # clear as it is
            clear.append((0.0 if score is None else score(moved), moved))
            if score is None or len(clear) == keep:
                break
        if clear:
            best = min(clear, key=lambda x: x[0])[1]
            parts = []
            if not np.array_equal(best.q0, traj.q0):
                parts.append(
                    f"centre moved from {np.round(traj.q0, 3).tolist()} to "
                    f"{np.round(best.q0, 3).tolist()} rad"
                )
            if np.any(scale < 1):
                parts.append(
                    "amplitudes of "
                    + ", ".join(
                        f"'{robot.joint_names[j]}' x{scale[j]:.2f}"
                        for j in np.nonzero(scale < 1)[0]
                    )
                )
            return ClearFourier(best, scale, True, "to clear collisions: " + "; ".join(parts))
        worst = hits.most_common(1)[0][0]
        drive = driving_joints(robot, worst) or list(range(n))
        scale[drive] *= SHRINK
    return ClearFourier(
        traj, np.ones(n), False,
        f"no clear excitation found (the most frequent collision: {' and '.join(worst)})",
    )  # fmt: skip
