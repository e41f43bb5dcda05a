"""Scenarios: a reference trajectory, an initial state and the plates on or off, run on the
simulator under the motor-side position controller.

- ``seven-stage`` (section 6.2 of the paper): stationary near the plate, approach until
  contact, press, hold, leave, free vibration, stationary. Works for any robot with a
  contact: the joint that moves the contact's link does the stages, the others hold.
- ``excitation``: a finite Fourier series on every joint, plates removed (identification).
- ``calibration``: one joint at a time swings while the others stay at zero, plates removed
  (accelerometer calibration, section 3.3).
- ``calibration-arm``: every joint moves at once (whole-arm calibration: the upstream joints
  tilt each axis, so d_S becomes observable), between poses designed for the calibration
  information (:mod:`sea_multilink.identification.calibration_design`), or random ones.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from sea_multilink.control.position import DEFAULT_KP_OVER_K, MotorPositionPD
from sea_multilink.errors import InputError
from sea_multilink.identification.calibration_design import design_calibration_path
from sea_multilink.motion.clear_fourier import clear_fourier
from sea_multilink.motion.collisions import checker_for
from sea_multilink.motion.scenario import Scenario, home_pose, pose_with_room
from sea_multilink.motion.trajectory import FourierTrajectory, MinJerkPath
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import SimulationResult, Simulator
from sea_multilink.sim.environment import SpringPlates

FloatArray = NDArray[np.float64]

STAGE_NAMES = (
    "stationary near the plate",
    "approach until contact",
    "press",
    "hold",
    "leave",
    "free vibration",
    "stationary",
)


def contact_angle(
    robot: SeaRobot, contact: int, q_home: FloatArray, joint: str | None = None
) -> tuple[int, float]:
    """The joint that presses (``joint``, else the one that best moves the contact point along
    its plate's normal at ``q_home``: largest |n · ∂p/∂q_j|) and the angle [rad] of that joint,
    nearest to ``q_home``, at which the point touches the plate (others at q_home). The search
    covers the joint's whole range, at most one turn centred on ``q_home`` (every distinct pose
    of a continuous joint)."""
    plates = SpringPlates(robot)
    if joint is None:
        J = robot.contact_jacobian(q_home, contact)
        j = int(np.argmax(np.abs(plates.normal[contact] @ J)))
    elif joint in robot.joint_names:
        j = robot.joint_names.index(joint)
    else:
        raise InputError(f"joint '{joint}' is not an SEA joint; SEA joints are {robot.joint_names}")
    lo = max(robot.q_lower[j], q_home[j] - np.pi)
    hi = min(robot.q_upper[j], q_home[j] + np.pi)

    def depth(x: float) -> float:
        q = q_home.copy()
        q[j] = x
        return float(plates.penetration(q)[contact])

    grid = np.linspace(lo, hi, 1441)
    d = np.array([depth(x) for x in grid])
    if depth(q_home[j]) > 0:
        raise InputError(
            f"contact '{robot.contact_names[contact]}' already penetrates its plate at the home "
            f"pose {q_home.tolist()}; move the plate"
        )
    crossings = np.nonzero((d[:-1] <= 0) & (d[1:] > 0) | (d[:-1] > 0) & (d[1:] <= 0))[0]
    if crossings.size == 0:
        raise InputError(
            f"contact '{robot.contact_names[contact]}' never touches its plate when joint "
            f"'{robot.joint_names[j]}' moves within [{lo:.3f}, {hi:.3f}] rad"
        )
    i = crossings[np.argmin(np.abs(grid[crossings] - q_home[j]))]
    return j, float(brentq(depth, grid[i], grid[i + 1], xtol=1e-12))


def seven_stage(
    robot: SeaRobot,
    *,
    contact: int = 0,
    press_torque: float = 6.0,
    standoff: float = 0.15,
    joint: str | None = None,
) -> Scenario:
    """The paper's seven-stage interaction (section 6.2) on any robot with a contact.

    Args:
        contact: index of the contact (plate) in the config.
        press_torque: external torque the press aims at [N·m] (from the series stiffness
            of the position loop, spring and plate; the simulation gives the actual value).
        standoff: distance of the start pose from the contact angle [rad].
        joint: the SEA joint that presses (default: the one that moves the contact point
            most along the plate's normal at home; the others hold their home angles).
    """
    if not robot.contact_names:
        raise InputError(f"robot '{robot.config.name}' has no contacts: seven-stage needs one")
    q_home = home_pose(robot)
    j, q_touch = contact_angle(robot, contact, q_home, joint)
    side = 1.0 if q_touch > q_home[j] else -1.0
    # Series stiffness from θ_d to the plate: position loop K_p, spring K, plate.
    q = q_home.copy()
    q[j] = q_touch
    J = robot.contact_jacobian(q, contact)[:, j]
    plate = robot.config.contacts[contact]
    n = np.asarray(plate.plate.normal) / np.linalg.norm(plate.plate.normal)
    k_env = plate.stiffness * float(n @ J) ** 2
    K = robot.K[j]
    k_series = 1.0 / (1.0 / (DEFAULT_KP_OVER_K * K) + 1.0 / K + 1.0 / k_env)
    depth = press_torque / k_series
    q_start, q_press = q_home.copy(), q_home.copy()
    q_start[j] = q_touch - side * standoff
    q_press[j] = q_touch + side * depth
    # stage 1 | 2+3: approach and press | 4: hold | 5: fast retreat | 6, 7: rest
    times = [0.0, 1.0, 2.2, 4.2, 4.45, 11.0]
    path = MinJerkPath(
        np.array(times), np.array([q_start, q_start, q_press, q_press, q_start, q_start])
    )
    return Scenario(
        name="seven-stage",
        reference=path,
        q0=q_start,
        duration=11.0,
        contacts=True,
        info={
            "joint": robot.joint_names[j],
            "contact": robot.contact_names[contact],
            "q_touch": q_touch,
            "q_press": float(q_press[j]),
            "k_env": k_env,
            "planned": {"approach": 1.0, "press_end": 2.2, "leave": 4.2, "end": 11.0},
        },
    )


def seven_stage_failure(result: SimulationResult, info: dict[str, object]) -> str | None:
    """Why a simulated seven-stage run is not one (None: its press touched the plate).

    A run whose contact never touches its plate has no press, hold or leave stage: every
    external-torque figure estimated from it is meaningless. The message says how far the
    pressing joint got towards the contact angle, and the usual causes.
    """
    if np.any(result.contact_force[:, 0] > 0):
        return None
    log, truth = result.log, result.log.truth
    assert truth is not None
    j = list(log.joint_names).index(str(info["joint"]))
    q_touch = float(info["q_touch"])  # type: ignore[arg-type]
    q0 = float(truth.q[0, j])
    reached = float(np.max(np.abs(truth.q[:, j] - q0)))
    return (
        f"seven-stage: contact '{info['contact']}' never touched its plate: joint "
        f"'{info['joint']}' moved at most {reached:.3g} rad of the {abs(q_touch - q0):.3g} rad "
        f"to the contact angle {q_touch:.4g} rad. Check that joint's motor_coulomb and "
        "torque_limit (a Coulomb friction the loop cannot overcome holds it still; init "
        "derives both from the URDF's effort limit) and the plate's position"
    )


def seven_stage_boundaries(result: SimulationResult, info: dict[str, object]) -> list[list[float]]:
    """Stage intervals [t0, t1) [s] of a seven-stage run, contact events from the truth."""
    t = result.log.t
    force = result.contact_force[:, 0]
    planned = info["planned"]
    assert isinstance(planned, dict)
    approach, press_end, leave, end = (
        float(planned[k]) for k in ("approach", "press_end", "leave", "end")
    )
    touching = force > 0
    after_approach = np.nonzero(touching & (t >= approach))[0]
    t_touch = float(t[after_approach[0]]) if after_approach.size else press_end
    released = np.nonzero(~touching & (t >= leave))[0]
    t_release = float(t[released[0]]) if released.size else leave
    t_still = min(t_release + 3.0, end)
    edges = [0.0, approach, t_touch, press_end, leave, t_release, t_still, end + result.log.t[1]]
    return [[edges[i], edges[i + 1]] for i in range(7)]


def excitation(
    robot: SeaRobot, *, duration: float = 20.0, seed: int = 0, harmonics: int = 5
) -> Scenario:
    """Fourier-series excitation of every joint within 60 % of its range (plates removed).

    Coefficients are random (seeded) and scaled so that |q - q0| stays within the range and
    |q̇| below 1.5 rad/s and the URDF's velocity limit, then made clear of collisions (its
    centre moved, else the joints that drive the colliding links swung less:
    :func:`~sea_multilink.motion.clear_fourier.clear_fourier`; the info's ``collisions`` says
    what was changed). ``excite`` optimises the coefficients for the regressor's condition
    number.
    """
    rng = np.random.default_rng(seed)
    q0 = pose_with_room(robot, home_pose(robot))
    f0 = 0.1
    a = rng.uniform(-1, 1, (robot.n, harmonics))
    b = rng.uniform(-1, 1, (robot.n, harmonics))
    traj = FourierTrajectory(q0, a, b, f0, ramp=1.0, duration=duration)
    t = np.linspace(0, duration, 4001)
    qs = np.array([traj(x) for x in t])
    span = np.minimum(np.minimum(robot.q_upper - q0, q0 - robot.q_lower), np.pi / 2) * 0.6
    amp = np.abs(qs - q0).max(axis=0)
    vel = np.abs(np.diff(qs, axis=0) / np.diff(t)[:, None]).max(axis=0)
    v_limit = np.asarray(robot.model.velocityLimit, float)
    v_cap = np.where((v_limit > 0) & (v_limit < 1.5), v_limit, 1.5)  # and the URDF's limit
    scale = np.minimum(span / np.maximum(amp, 1e-9), v_cap / np.maximum(vel, 1e-9))
    traj = FourierTrajectory(q0, a * scale[:, None], b * scale[:, None], f0, 1.0, duration)
    clear = clear_fourier(robot, checker_for(robot, home_pose(robot)), traj, seed=seed)
    traj = clear.trajectory
    return Scenario(
        "excitation",
        traj,
        traj.q0,
        duration,
        contacts=False,
        info={"seed": seed, "collisions": clear.note},
    )


#: Peak speed of a minimum-jerk move of Δq over T, in units of Δq / T (ds/dτ at τ = 1/2).
MIN_JERK_PEAK = 15.0 / 8.0


def calibration(
    robot: SeaRobot,
    *,
    joint: str | None = None,
    seconds_per_joint: float = 10.0,
    amplitude: float = 1.0,
) -> Scenario:
    """One joint at a time swings through ±``amplitude`` [rad] (clipped to its limits) at
    several speeds while the others stay at the home pose; plates removed (section 3.3).

    Each direction of a swing is clipped to the angles the joint reaches from home without a
    collision (:meth:`~sea_multilink.motion.collisions.CollisionChecker.clear_range`: the
    URDF's collision geometry and the floor, 0.05 rad short of the first contact); the info's
    ``clipped`` names each clipped joint with the range it swings through [rad]. A segment
    whose speed would pass the joint's URDF velocity limit is slowed to it (a minimum-jerk
    move of Δq over T peaks at 15/8 Δq/T); the info's ``slowed`` names those joints with the
    seconds their swings took [s] (a real arm's controller refuses a faster reference, and the
    log gate, docs/log-format.md, would take such samples for glitches)."""
    q_home = home_pose(robot)
    checker = checker_for(robot, q_home)
    joints = list(robot.joint_names) if joint is None else [joint]
    for name in joints:
        if name not in robot.joint_names:
            raise InputError(
                f"joint '{name}' is not an SEA joint; SEA joints are {list(robot.joint_names)}"
            )
    # Swing pattern: fractions of the amplitude and segment durations (fast and slow).
    pattern = [(1.0, 1.5), (-1.0, 2.0), (0.5, 0.8), (-0.5, 0.8), (1.0, 1.2), (0.0, 1.5)]
    scale = seconds_per_joint / (sum(d for _, d in pattern) + 2.2)
    times, points, t = [0.0], [q_home.copy()], 1.0
    times.append(t)
    points.append(q_home.copy())
    clipped: dict[str, list[float]] = {}
    slowed: dict[str, float] = {}
    v_limit = np.asarray(robot.model.velocityLimit, float)
    for name in joints:
        j = robot.joint_names.index(name)
        v_j = v_limit[j] if 0 < v_limit[j] < 1e10 else np.inf
        lo, hi = robot.q_lower[j] + 0.05, robot.q_upper[j] - 0.05
        lo, hi = max(lo, q_home[j] - amplitude), min(hi, q_home[j] + amplitude)
        clear = checker.clear_range(q_home, j, lo, hi)
        if clear != (lo, hi):
            clipped[name] = [round(clear[0], 4), round(clear[1], 4)]
        lo, hi = clear
        start, planned = t, 0.0
        for frac, dur in [*pattern, (0.0, 1.2)]:  # the last: back home
            q = q_home.copy()
            q[j] = np.clip(q_home[j] + frac * amplitude, lo, hi)
            planned += dur * scale
            t += max(dur * scale, MIN_JERK_PEAK * abs(q[j] - points[-1][j]) / v_j)
            times.append(t)
            points.append(q)
        if t - start > planned + 1e-9:
            slowed[name] = round(t - start, 3)
    duration = t + 1.0
    return Scenario(
        "calibration",
        MinJerkPath(np.array(times), np.array(points)),
        q_home,
        duration,
        contacts=False,
        info={"joints": joints, "clipped": clipped, "slowed": slowed},
    )


def calibration_arm(
    robot: SeaRobot,
    *,
    duration: float = 64.0,
    amplitude: float = 0.8,
    seed: int = 0,
    design: str = "information",
    v_max: float | None = None,
    a_max: float | None = None,
) -> Scenario:
    """Every joint moves at once (whole-arm calibration, ``calibrate --sensor all``), so that
    each joint axis is tilted and turned by the joints upstream and the positions along the
    axes (d_S) become observable; plates removed. Rest-to-rest minimum-jerk moves between
    poses within ±``amplitude`` [rad] of home (and 0.05 rad inside the limits), from home back
    to it, ``duration`` [s] long: a path a real arm can follow. Default 64 s: the designed
    path's length at which every parameter the arm's motion determines met its target on
    arm3, tilt3 and the Panda; at 16 s about one in three of those determined only to about
    their target missed it (docs/identification.md, ``benchmarks/bench_calibration.py``).

    ``design="information"`` (default): the poses and move times of
    :func:`~sea_multilink.identification.calibration_design.design_calibration_path`, chosen
    (seeded) for the calibration information of every sensor, each move as fast as the
    config's ``identification.excitation`` caps (v_max, a_max) and 80 % of the torque limits
    allow (``v_max`` [rad/s], ``a_max`` [rad/s²] override those caps). ``design="random"``:
    the earlier path, moves every 1.2 s between random poses (speeds up to 15/8 ·
    2·amplitude / 1.2 s, not capped), each redrawn until its move and its move back home
    are clear of collisions (:mod:`sea_multilink.motion.collisions`; the designed path's
    poses are chosen the same way).
    """
    q_home = home_pose(robot)
    if design == "information":
        d = design_calibration_path(
            robot, duration=duration, amplitude=amplitude, seed=seed, v_max=v_max, a_max=a_max
        )
        return Scenario(
            "calibration-arm",
            d.path,
            q_home,
            d.duration,
            contacts=False,
            info={
                "joints": list(robot.joint_names),
                "design": "information",
                "predicted_worst_se_over_target": d.worst,
            },
        )
    if design != "random":
        raise InputError(
            f"calibration-arm design must be 'information' or 'random', got {design!r}"
        )
    rng = np.random.default_rng(seed)
    lo, hi = robot.q_lower + 0.05, robot.q_upper - 0.05
    step = 1.2
    n_moves = max(2, int((duration - 2.0) / step))
    times = [0.0, 0.5]
    points = [q_home.copy(), q_home.copy()]
    checker = checker_for(robot, q_home)
    for _ in range(n_moves - 1):
        # redrawn until the move there and the move from there home are clear of collisions
        for _draw in range(100):
            q = np.clip(q_home + rng.uniform(-amplitude, amplitude, robot.n), lo, hi)
            if (
                checker.first_on_segment(points[-1], q) is None
                and checker.first_on_segment(q, q_home) is None
            ):
                break
        else:
            raise InputError(
                f"calibration-arm (random): 100 random poses within ±{amplitude:g} rad of home "
                f"all collide on the way ({checker.describe()}); try a smaller amplitude"
            )
        points.append(q)
        times.append(times[-1] + step)
    points.append(q_home.copy())
    times.append(times[-1] + step)
    return Scenario(
        "calibration-arm",
        MinJerkPath(np.array(times), np.array(points)),
        q_home,
        times[-1] + 0.5,
        contacts=False,
        info={"joints": list(robot.joint_names), "design": "random"},
    )


SCENARIOS: dict[str, Callable[..., Scenario]] = {
    "seven-stage": seven_stage,
    "excitation": excitation,
    "calibration": calibration,
    "calibration-arm": calibration_arm,
}


def scenario_controller(robot: SeaRobot, scenario: Scenario) -> MotorPositionPD:
    """The controller every scenario runs under, on the simulator and on a rig: the
    motor-side PD with gravity feed-forward tracking the scenario's reference."""
    return MotorPositionPD(robot, scenario.reference)


def run_scenario(
    robot: SeaRobot,
    scenario: Scenario,
    *,
    seed: int | None = None,
    substeps: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimulationResult:
    """Simulate a scenario under the motor-side PD with gravity feed-forward.

    The result's ``meta`` holds the scenario's name and info and, for seven-stage, the stage
    intervals found from the true contact force.
    """
    sim = Simulator(robot, seed=seed, substeps=substeps, contacts=scenario.contacts)
    sim.reset(q0=scenario.q0)
    controller = scenario_controller(robot, scenario)
    result = sim.run(controller, scenario.duration, progress=progress)
    result.meta.update({"scenario": scenario.name, **scenario.info})
    if scenario.name == "seven-stage":
        result.meta["stages"] = seven_stage_boundaries(result, scenario.info)
        result.meta["stage_names"] = list(STAGE_NAMES)
    return result
