"""Simulator runs for identification: static torque steps (stiffness) and an excitation
trajectory (link and motor dynamics), both contact-free (τ_ext = 0).

- :func:`stiffness_steps`: each joint in turn is moved to poses where gravity loads it with
  torques of different sizes and directions and held there, every pose reached once from
  below and once from above (the motor's static friction then shows as a hysteresis of
  ±f_c that :mod:`sea_multilink.identification.stiffness` fits and removes); a joint that
  gravity hardly loads from home is swept with its upstream joints tilted
  (:func:`loading_pose`).
- :func:`run_excitation`: drive an :class:`~sea_multilink.identification.excitation.Excitation`
  (optimised Fourier series) under the motor-side PD.
- :func:`rig_truth` and :func:`uncalibrated`: the truth the rig's identification is
  checked against (read from the robot the log was simulated with), and a config as a user
  writes it before calibration (tests, benchmarks).
- :func:`as_recorded`: a simulated log cut as real recordings are, started and stopped
  mid-motion, with a dropout (tests, benchmarks).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.config import DhMount, RobotConfig, XyzRpyMount
from sea_multilink.errors import InputError
from sea_multilink.experiments.scenarios import run_scenario
from sea_multilink.log import SeaLog, TrueState
from sea_multilink.motion.collisions import checker_for
from sea_multilink.motion.scenario import Scenario, home_pose
from sea_multilink.motion.trajectory import MinJerkPath
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import SimulationResult

FloatArray = NDArray[np.float64]

#: Peak speed of a minimum-jerk move over its mean speed (15/8).
MIN_JERK_PEAK = 1.875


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
    fitted), moves of at least ``move_s`` [s] (longer where the URDF velocity limit needs it:
    the move from one joint's last pose to the next joint's first carries both by
    ``amplitude``, 4.5 rad/s at 0.5 s, beyond the Talos wrist's 1.76 rad/s, whose log then
    held "impossible" samples) and ``hold_s`` [s] holds; the other joints stay at the home
    pose (a pose clipped to the same limit as the one before is held once), or, where
    gravity loads the joint too little there, at :func:`loading_pose` (its
    upstream joints tilted within their limits: the xArm7's joint 5, whose axis is vertical
    at home, is loaded once joint 2 or 4 tilts it). Each direction of a sweep is clipped to
    the angles the joint reaches from its base pose clear of self-collision and the floor
    (:meth:`~sea_multilink.motion.collisions.CollisionChecker.clear_range`; the info's
    ``clipped`` names those joints with the range they sweep [rad])."""
    q_home = home_pose(robot)
    names = list(robot.joint_names) if joint is None else [joint]
    for name in names:
        if name not in robot.joint_names:
            raise InputError(
                f"joint '{name}' is not an SEA joint; SEA joints are {list(robot.joint_names)}"
            )
    vel = np.asarray(robot.model.velocityLimit, float)
    vel = np.where(np.isfinite(vel) & (vel > 0), vel, np.inf)
    times, points, holds, t = [0.0], [q_home.copy()], [], 0.5
    times.append(t)
    points.append(q_home.copy())
    up = np.linspace(-amplitude, amplitude, poses)
    bases: dict[str, FloatArray] = {}
    clipped: dict[str, list[float]] = {}
    checker = checker_for(robot, q_home)
    previous = q_home
    for name in names:
        j = robot.joint_names.index(name)
        base = bases[name] = loading_pose(robot, j, q_home, up)
        # into a new base pose (tilted, or back from one) on its own, then held while nothing
        # else moves: the joints that moved then rest at their new load, not while joint j's
        # first move still settles around them (a load change under a stuck motor)
        into = base.copy()
        into[j] = points[-1][j]
        # joint j's sweep from base, each direction clipped to what it reaches without a
        # collision (the UR5's and the Z1's shoulder, whose sweep from home by 1.2 rad
        # brings the wrist to the surface they stand on)
        lo, hi = robot.q_lower[j] + 0.05, robot.q_upper[j] - 0.05
        clear = checker.clear_range(base, j, max(lo, q_home[j] - amplitude),
                                    min(hi, q_home[j] + amplitude))  # fmt: skip
        if clear != (max(lo, q_home[j] - amplitude), min(hi, q_home[j] + amplitude)):
            clipped[name] = [round(clear[0], 4), round(clear[1], 4)]
        sweep = _sweep(robot, j, base, q_home, np.concatenate([up, up[-2::-1]]), clear)
        for q in ([into] if not np.array_equal(base, previous) else []) + sweep:
            if np.array_equal(q, points[-1]):
                # angles clipped to the same limit (the xArm7's joint 4, 0.19 rad below home):
                # holding the pose again adds nothing but windows of the joints that moved
                # into it, all at one load (15 of joint 2's, which pulled its K 0.5 % off)
                continue
            t += max(move_s, MIN_JERK_PEAK * float(np.max(np.abs(q - points[-1]) / vel)))
            times.append(t)
            points.append(q)
            if q is not into:
                holds.append((t + 0.2 * hold_s, t + hold_s))
            t += hold_s
            times.append(t)
            points.append(q)
        previous = base
    duration = t + 0.2
    sc = Scenario(
        "stiffness",
        MinJerkPath(np.array(times), np.array(points)),
        q_home,
        duration,
        contacts=False,
        info={
            "joints": names,
            "holds": holds,
            "bases": {k: v.tolist() for k, v in bases.items()},
            "clipped": clipped,
        },
    )
    return sc, holds


#: A joint whose gravity torque spans less than this over its sweep from home [N·m] (twice
#: the 0.5 N·m the stiffness fit needs, ``stiffness.fit_stiffness``) is swept from a pose
#: with its upstream joints tilted, where one loads it more.
LOADING_SPAN = 1.0
#: Fraction of a joint's torque limit that gravity may take at any hold of the tilted pose.
LOADING_TORQUE_SHARE = 0.8


def _sweep(
    robot: SeaRobot,
    j: int,
    base: FloatArray,
    q_home: FloatArray,
    offsets: FloatArray,
    clear: tuple[float, float] | None = None,
) -> list[FloatArray]:
    """The poses of joint j's holds: ``base`` with q_j = q_home_j + offsets, within its limits
    less 0.05 rad (and within ``clear`` [rad], the angles it reaches from base clear of
    collisions, when given)."""
    lo, hi = robot.q_lower[j] + 0.05, robot.q_upper[j] - 0.05
    if clear is not None:
        lo, hi = max(lo, clear[0]), min(hi, clear[1])
    out = []
    for x in offsets:
        q = base.copy()
        q[j] = np.clip(q_home[j] + x, lo, hi)
        out.append(q)
    return out


def loading_pose(
    robot: SeaRobot, j: int, q_home: FloatArray, offsets: FloatArray, *, candidates: int = 96
) -> FloatArray:
    """The pose [rad] from which joint ``j`` sweeps ``q_home[j] + offsets`` in the stiffness
    run: ``q_home``, unless gravity's torque on the joint spans less than
    :data:`LOADING_SPAN` over that sweep; then the pose, among ``q_home`` with the joints
    upstream of j (those that carry it) moved singly by ±π/4, ±π/2 or together at seeded
    random angles (within their limits less 0.05 rad, within π/2 of home), whose sweep spans
    the most gravity torque on j (of those within 90 % of the most, the one nearest home).

    A candidate is kept only if at every hold of its sweep gravity takes at most
    :data:`LOADING_TORQUE_SHARE` of every joint's torque limit and no joint origin goes
    lower than at home or below the base (z = 0), and the moves to it and along its sweep must
    be clear of self-collision and the floor (:mod:`sea_multilink.motion.collisions`; the
    first clear one in the order of preference).
    A joint no upstream tilt loads by :data:`LOADING_SPAN` (a vertical base joint, a link
    whose centre of mass is near its axis: the xArm7's joint 7, 0.011 N·m at most) keeps
    ``q_home``; ``identify`` then says why (``stiffness.unloaded_reason``)."""

    def span(base: FloatArray) -> float:
        return float(
            np.ptp([robot.gravity_torque(q)[j] for q in _sweep(robot, j, base, q_home, offsets)])
        )

    home_span = span(q_home)
    jid = robot.model.getJointId(robot.joint_names[j])
    upstream = [
        robot.joint_names.index(str(robot.model.names[i]))
        for i in robot.model.supports[jid]
        if 0 < i != jid and str(robot.model.names[i]) in robot.joint_names
    ]
    if home_span >= LOADING_SPAN or not upstream:
        return q_home
    lo = np.maximum(robot.q_lower + 0.05, q_home - math.pi / 2)
    hi = np.minimum(robot.q_upper - 0.05, q_home + math.pi / 2)
    data = robot.new_data()

    def lowest(q: FloatArray) -> float:
        pin.forwardKinematics(robot.model, data, q)
        return min(float(data.oMi[i].translation[2]) for i in range(1, robot.model.njoints))

    floor = min(0.0, lowest(q_home))
    cands = []
    for u in upstream:
        for d in (-math.pi / 2, -math.pi / 4, math.pi / 4, math.pi / 2):
            q = q_home.copy()
            q[u] = np.clip(q_home[u] + d, lo[u], hi[u])
            cands.append(q)
    rng = np.random.default_rng(j)
    for _ in range(candidates):
        q = q_home.copy()
        q[upstream] = rng.uniform(lo[upstream], hi[upstream])
        cands.append(q)
    scored = []
    for base in cands:
        sweep = _sweep(robot, j, base, q_home, offsets)
        if any(
            np.any(np.abs(robot.gravity_torque(q)) > LOADING_TORQUE_SHARE * robot.torque_limit)
            or lowest(q) < floor - 1e-9
            for q in sweep
        ):
            continue
        scored.append((span(base), float(np.linalg.norm(base - q_home)), base))
    if not scored:
        return q_home
    best = max(s for s, _, _ in scored)
    if best < LOADING_SPAN:  # no tilt loads it enough: the iiwa's joint 3, 0.51 N·m at best,
        return q_home  # whose holds then spanned less than the fit's 0.5 N·m each way
    # preferred: within 90 % of the most, nearest home; then by span. The first whose moves
    # (home to it, along its sweep) are clear of collisions (checked in that order: checking
    # every candidate would cost seconds per joint)
    checker = checker_for(robot, q_home)
    near = sorted((c for c in scored if c[0] >= 0.9 * best), key=lambda c: c[1])
    rest = sorted((c for c in scored if c[0] < 0.9 * best), key=lambda c: -c[0])
    for s_, _, base in near + rest:
        if s_ < LOADING_SPAN:
            break
        path = [q_home, base, *_sweep(robot, j, base, q_home, offsets)]
        if all(checker.first_on_segment(a, b) is None for a, b in itertools.pairwise(path)):
            return base
    return q_home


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


def rig_truth(robot: SeaRobot) -> dict[str, float]:
    """The single-joint rig's parameters in the paper's form (K, section 5; Table 4) as the
    robot holds them, their one home (the bundled paper_rig's are Table 4: tests/test_robot.py
    checks them against the paper): K, J_m, f_v, f_c, C_link from the config's joint; J_link =
    M(q), constant for one joint; mgl_x, mgl_y from the URDF's gravity torque
    g(q) = mgl_x sin q - mgl_y cos q (Eq. 6)."""
    if robot.n != 1:
        raise InputError(
            f"rig_truth is for a single-joint rig; '{robot.config.name}' has {robot.n}"
        )
    return {
        "K": float(robot.K[0]),
        "J_link": float(robot.mass_matrix([0.3])[0, 0]),
        "mgl_x": float(robot.gravity_torque([math.pi / 2])[0]),
        "mgl_y": float(-robot.gravity_torque([0.0])[0]),
        "C_link": float(robot.C_link[0]),
        "J_m": float(robot.J_m[0]),
        "f_v": float(robot.f_v[0]),
        "f_c": float(robot.f_c[0]),
    }


def uncalibrated(cfg: RobotConfig) -> RobotConfig:
    """The config as a user writes it before calibration: accelerometer mounts off by 1-2 cm
    and 2-3°, biases unknown (zero)."""
    accs = []
    for a in cfg.accelerometers:
        m = a.mount
        if isinstance(m, DhMount):
            m = DhMount(
                theta_S=m.theta_S + 0.05, d_S=m.d_S, r_S=m.r_S - 0.02, alpha_S=m.alpha_S - 0.04
            )
        else:
            m = XyzRpyMount(
                xyz=tuple(np.add(m.xyz, [0.01, 0.0, 0.01])),
                rpy=tuple(np.add(m.rpy, [0.03, -0.03, 0.03])),
            )
        accs.append(a.model_copy(update={"mount": m, "bias": (0.0, 0.0, 0.0)}))
    return cfg.model_copy(update={"accelerometers": accs})


def mid_swing(log: SeaLog, joint: int) -> SeaLog:
    """The ticks of ``log`` between the fastest tick of ``joint`` in its first quarter (from
    1/8 to 1/3 of the log) and the fastest in its last (from 2/3 to 7/8): a recording that
    starts and stops in motion, as someone who stops it by hand leaves it."""
    v = np.abs(np.gradient(log.q[:, joint], log.Ts))
    n = log.n_ticks
    i0 = int(np.argmax(v[n // 8 : n // 3])) + n // 8
    i1 = int(np.argmax(v[2 * n // 3 : 7 * n // 8])) + 2 * n // 3
    return log.ticks(i0, i1 + 1)


def as_recorded(
    log: SeaLog, start_s: float, stop_s: float, dropout: tuple[float, float] | None = None
) -> SeaLog:
    """The ticks of ``log`` with start_s <= t < stop_s [s], without those in the
    ``dropout`` interval [t0, t1) [s] (a recording that starts and stops mid-motion and
    loses samples: a gap in ``t``)."""
    keep = (log.t >= start_s) & (log.t < stop_s)
    if dropout is not None:
        keep &= ~((log.t >= dropout[0]) & (log.t < dropout[1]))
    T = log.truth
    truth = None
    if T is not None:
        truth = TrueState(T.q[keep], T.dq[keep], T.ddq[keep], T.theta[keep], T.tau_ext[keep])
    ref = None if log.tau_ext_ref is None else log.tau_ext_ref[keep]
    return replace(
        log,
        t=log.t[keep],
        q=log.q[keep],
        theta=log.theta[keep],
        tau_m=log.tau_m[keep],
        acc=log.acc[keep],
        tau_ext_ref=ref,
        truth=truth,
    )
