"""A starting config for a user's robot from its URDF (``sea-multilink init``).

Writes the project layout for one robot::

    DIR/configs/NAME.yaml      every movable joint an SEA joint or locked, an accelerometer per
                               moving link, a contact + plate for the seven-stage experiment
    DIR/urdf/NAME.urdf         (with ``copy_urdf``) a copy of the URDF; else the config refers to it
    DIR/calibration/NAME/      where ``identify`` and ``calibrate`` write, and the config reads

Values the URDF cannot give (stiffness, motor inertia, friction, sensor mounts and specs) are
physically plausible placeholders derived from the link inertias, each marked
``# PLACEHOLDER`` in the file; ``sea-multilink check`` lists the ones still there. The file is
loaded back with :class:`~sea_multilink.robot.SeaRobot` before it is kept, so what ``init``
writes always passes ``check``.
"""

from __future__ import annotations

import copy
import math
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.config import (
    EXAMPLE_ROBOT_DATA_PREFIX,
    MAX_TS,
    bundled_config_path,
    load_config,
)
from sea_multilink.errors import ConfigError, InputError
from sea_multilink.io_utils import atomic_write_text
from sea_multilink.motion.scenario import home_pose
from sea_multilink.robot import (
    SeaRobot,
    as_revolute_urdf,
    build_models,
    example_robot_data_urdf,
    joint_axis,
    parse_urdf,
    resolve_urdf,
    workspace_poses,
)

FloatArray = NDArray[np.float64]

#: Marker of a value the user must replace with the robot's own.
PLACEHOLDER = "PLACEHOLDER"
#: Joint names that are grippers or fingers: locked, not SEA joints.
_GRIPPER = re.compile(r"finger|gripper|jaw|hand", re.IGNORECASE)
#: Target of the placeholder stiffness: the locked-motor link mode at this frequency [Hz] at
#: the joint's largest inertia over the workspace (the mode's lowest value).
_LINK_MODE_HZ = 15.0
#: Damping ratio of the placeholder link_viscous at that mode (C_link = 2 ζ √(K max M_jj)), so
#: at least this on every pose: with init's former 0.01 J_m (ζ ≈ 1e-4) the user's iiwa14 held
#: by its motor PD grew at 118 Hz on joint 3 (docs/control.md, "Soft environments").
_LINK_DAMPING = 0.01
#: ω_max · (Ts / substeps) at or below this keeps the integrator accurate (docs/config.md).
_OMEGA_STEP = 0.05
#: Accelerometer and contact points closer than this to their joint axis are moved out [m].
_MIN_LEVER = 0.05
#: Angle [rad] of the pressing joint, from home, at which the plate is touched.
_TOUCH_ANGLE = 0.1
#: A URDF effort limit above this multiple of the torque the joint needs (2 x its largest
#: gravity load + 1 N·m + M_jj x 10 rad/s²) is a placeholder, not the actuator's: solo12.urdf
#: has effort="1000" on 0.3 kg legs (about 700x), which made f_c = 20 N·m and held the legs
#: still; the arms example-robot-data ships are at most 37x.
_EFFORT_PLACEHOLDER_RATIO = 100.0
#: Bound on ω·Ts of a joint's spring modes (the locked-motor link mode √(K / max_q M_jj), the
#: locked-link motor mode √(K / J_m)): a motor loop sampled at Ts lags a mode by about ω·Ts (a
#: tick: its backward difference and the hold) before any filter, and past 90° it stops
#: damping the mode and can feed it (docs/control.md, "Why the held arm grows": the iiwa's
#: 118 Hz at ω·Ts = 1.48, ζ = 1e-4); π/4 leaves half of that to the loop's filters. 8 samples
#: per period.
MODE_TS_BOUND = math.pi / 4
#: J_m more than this multiple of init's rule (half the joint's largest M_jj), or less than its
#: inverse, is reported by ``check``: the rule puts the motor's mode near the link's.
JM_RULE_RATIO = 100.0


@dataclass(frozen=True)
class InitResult:
    """What ``init`` wrote: the config, the calibration directory, and the URDF it uses."""

    config: Path
    calibration_dir: Path
    urdf: Path
    sea_joints: tuple[str, ...]
    locked_joints: tuple[str, ...]
    press_joint: str
    substeps: int
    #: What init did not take from the URDF, and why (printed by the CLI).
    notes: tuple[str, ...] = ()


def _sig(x: float, digits: int = 2) -> float:
    """x rounded to ``digits`` significant figures (placeholders read as round numbers)."""
    if x == 0 or not math.isfinite(x):
        return 0.0
    return round(x, digits - 1 - math.floor(math.log10(abs(x))))


def _num(x: float) -> str:
    return f"{x:.6g}"


def _vec(v: FloatArray | list[float]) -> str:
    return "[" + ", ".join(_num(float(x)) for x in v) + "]"


def _urdf_reference(urdf: str, config_dir: Path) -> str:
    if urdf.startswith(EXAMPLE_ROBOT_DATA_PREFIX):
        return urdf
    return Path(os.path.relpath(Path(urdf).resolve(), config_dir.resolve())).as_posix()


def _lever_point(p: FloatArray, axis: FloatArray) -> FloatArray:
    """``p`` (in the link frame, the joint axis through its origin) moved at least _MIN_LEVER
    away from the axis, so that the joint's motion moves it."""
    u = axis / np.linalg.norm(axis)
    radial = p - (p @ u) * u
    r = float(np.linalg.norm(radial))
    if r >= _MIN_LEVER:
        return p
    if r < 1e-6:  # on the axis: pick the link-frame direction most perpendicular to it
        # (this used to move the point by _MIN_LEVER - 1 m along it: the user's iiwa14 got
        # its link-7 sensor and its contact at x = -0.95 m, for a COM on the axis)
        e = np.eye(3)[int(np.argmin(np.abs(u)))]
        radial = e - (e @ u) * u
        return p + _MIN_LEVER * radial / float(np.linalg.norm(radial))
    return p + (_MIN_LEVER - r) * radial / r


#: Link encoders are sized so that the spring-torque step K·2π/2^bits is at most this share of
#: the torque limit (docs/robots.md, "Encoders": the UR5's 17-bit shoulder quantised its force
#: step at 0.96 N·m), within the bits of real absolute link encoders.
SPRING_TORQUE_STEP = 1e-3
_LINK_ENCODER_BITS = (17, 23)


def link_encoder_bits(K: float, torque_limit: float) -> int:
    """init's link-encoder resolution [bits] for a spring K [N·m/rad] and a torque limit [N·m]:
    the fewest bits whose spring-torque step K·2π/2^bits is ≤ 0.1 % of the limit, within
    17-23."""
    need = math.ceil(math.log2(2 * math.pi * K / (SPRING_TORQUE_STEP * torque_limit)))
    return int(min(max(need, _LINK_ENCODER_BITS[0]), _LINK_ENCODER_BITS[1]))


def _joint_lines(
    name: str, K: float, J_m: float, C_link: float, limit: float, sensor: bool,
    limit_note: str = "",
) -> list[str]:  # fmt: skip
    bits = link_encoder_bits(K, limit)
    lines = [
        f"  - name: {name}",
        f"    stiffness: {_num(K)}          # K [N m/rad]  {PLACEHOLDER}: the spring's measured K",
        f"    motor_inertia: {_num(J_m)}    # J_m at the link side [kg m^2]  {PLACEHOLDER}",
        f"    motor_viscous: {_num(_sig(4 * J_m))}    # f_v [N m s/rad]  {PLACEHOLDER}",
        f"    motor_coulomb: {_num(_sig(0.02 * limit))}    # f_c [N m]  {PLACEHOLDER}",
        f"    link_viscous: {_num(C_link)}     # C_link [N m s/rad]  {PLACEHOLDER}",
        f"    gear_ratio: 100.0            # {PLACEHOLDER}",
        "    motor_encoder_bits: 14       # counts per motor revolution, before the gear  "
        f"{PLACEHOLDER}",
        f"    link_encoder_bits: {bits}        # spring-torque step "
        f"{2 * math.pi * K / 2**bits / limit:.2%} of the torque limit  {PLACEHOLDER}",
        f"    torque_limit: {_num(limit)}   # [N m] at the link side{limit_note}",
        f"    motor_torque_noise: {_num(_sig(0.001 * limit))}   # [N m] std  {PLACEHOLDER}",
    ]
    if sensor:
        lines += [
            "    torque_sensor:               # reference torque sensor for the contact "
            f"{PLACEHOLDER}",
            "      rate: 200.0                # [Hz]",
            f"      resolution: {_num(_sig(limit / 4000))}   # [N m]",
            f"      range: {_num(limit)}       # [N m]",
            "      latency: 0.002             # [s]",
            f"      noise: {_num(_sig(limit / 8000))}        # [N m]",
        ]
    return lines


def init_robot(
    name: str,
    urdf: str | Path,
    directory: str | Path = ".",
    *,
    copy_urdf: bool = False,
    Ts: float = 0.002,
    force: bool = False,
    tip: str | None = None,
    joints: list[str] | None = None,
) -> InitResult:
    """Write DIR/configs/NAME.yaml (and DIR/calibration/NAME/) for the URDF's robot.

    Args:
        name: the robot's name (file names and the config's ``name``).
        urdf: a URDF file, or ``example-robot-data:<robot>_description/urdf/<file>.urdf``.
        directory: where the layout is written.
        copy_urdf: copy the URDF to DIR/urdf/NAME.urdf (relative mesh paths then break;
            ``package://`` ones do not) instead of referring to it.
        Ts: control period [s].
        force: replace an existing config of that name (else refused).
        tip: SEA joints only on the chain from the URDF's root to this link (one arm of a
            two-armed robot, one leg); the other joints are locked.
        joints: SEA joints only these (by name); the other joints are locked.

    Raises:
        InputError: a bad name, an existing config without ``force``, a robot with no
            revolute joint or with a floating base.
        ConfigError: the URDF cannot be read.
    """
    _check_name(name)
    if not (math.isfinite(Ts) and 0 < Ts <= MAX_TS):
        raise InputError(
            f"--Ts {Ts:g} is not allowed: the control period is in seconds, in (0, {MAX_TS:g}] "
            "(2 ms is 0.002; the springs' dynamics are tens of Hz)"
        )
    root = Path(directory)
    config_path = root / "configs" / f"{name}.yaml"
    if config_path.exists() and not force:
        raise InputError(
            f"{config_path} exists; init never overwrites a config (give another name, another "
            "--dir, or --force to replace it)"
        )
    urdf_text = str(urdf)
    if urdf_text.startswith(EXAMPLE_ROBOT_DATA_PREFIX):
        source = example_robot_data_urdf(urdf_text)
    else:
        source = Path(urdf_text).expanduser().resolve()
        if source.is_dir():
            raise InputError(f"--urdf {urdf_text}: is a directory ({source}); give the .urdf file")
        if not source.is_file():
            raise InputError(f"--urdf {urdf_text}: no such file ({source})")
    tree, urdf_joints, _ = parse_urdf(source)
    full = pin.buildModelFromXML(as_revolute_urdf(copy.deepcopy(tree)))
    mimics = {n: j.mimic for n, j in urdf_joints.items() if j.mimic is not None}
    sea, locked = _classify(full, source, set(mimics))
    if tip is not None or joints is not None:
        sea, locked = _select(full, source, sea, locked, tip=tip, joints=joints)
    for follower, leader in mimics.items():
        if leader in sea:
            raise InputError(
                f"{source}: joint '{follower}' mimics the joint '{leader}' (<mimic>), which "
                "would be an SEA joint; sea_multilink does not model mimic couplings: remove "
                "the <mimic> (the follower is then locked) or write the config by hand"
            )
    lock_values = {}
    for jn in locked:
        iq = full.idx_qs[full.getJointId(jn)]
        lo, hi = full.lowerPositionLimit[iq], full.upperPositionLimit[iq]
        lock_values[jn] = float(np.clip(0.0, lo, hi))
    _, model, _, _ = build_models(tree, lock_values, source)
    data = model.createData()
    order = [str(model.names[i]) for i in range(1, model.njoints)]  # velocity order
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    home = np.where((lower <= 0) & (upper >= 0), 0.0, 0.5 * (lower + upper))
    home = np.clip(home, lower + 0.05, upper - 0.05) if np.all(upper - lower > 0.1) else home
    poses = workspace_poses(lower, upper)
    gravity_load = _max_gravity_torque(model, data, poses)
    M_max = _max_inertia(model, data, [home, *poses])  # each joint's largest M_jj [kg·m²]
    effort = np.asarray(model.effortLimit, float)
    need = 2.0 * gravity_load + 1.0 + 10.0 * M_max  # [N·m]
    distrusted = effort > _EFFORT_PLACEHOLDER_RATIO * need
    notes = tuple(
        f"joint '{order[i]}': the URDF's effort limit {effort[i]:g} N·m is "
        f"{effort[i] / need[i]:.0f}x the {need[i]:.2g} N·m it needs (a placeholder?): "
        "torque_limit and the friction and noise placeholders come from its gravity load"
        for i in np.nonzero(distrusted)[0]
    )

    # K and J_m from each joint's largest inertia over the workspace, not at home: the iiwa's
    # base joint has M_11 = 0.10 kg·m² at home (arm upright) and 5.2 over its workspace, so
    # K from home (910 N·m/rad against 46 000 on joint 2) put its mode at 2.1 Hz there
    # Floors K >= 50 N·m/rad and J_m >= 0.01 kg·m² (a real spring and rotor). On a very light
    # link they break the rule (the xArm7's joint 7, M_77 = 1.4e-4 kg·m²: its link mode at 95
    # Hz, ω·Ts = 1.2, J_m 143x the rule): init says so below, as check does. Capping them
    # there instead (K = 19, J_m = 0.0063) slowed that held joint's loop enough to move the
    # xArm7's force-step design from rung 0.9 to 0.7 (docs/config.md)
    K = np.array(
        [max(50.0, _sig((2 * math.pi * _LINK_MODE_HZ) ** 2 * M_max[i])) for i in range(len(order))]
    )
    J_m = np.array([max(0.01, _sig(0.5 * M_max[i])) for i in range(len(order))])
    C_link = np.array(
        [_sig(2.0 * _LINK_DAMPING * math.sqrt(K[i] * M_max[i])) for i in range(len(order))]
    )
    limit = np.array(
        [
            _sig(effort[i])
            if effort[i] > 0 and not distrusted[i]
            else max(10.0, _sig(3.0 * gravity_load[i]))
            for i in range(len(order))
        ]
    )
    limit = np.maximum(limit, [_sig(2.0 * g + 1.0) for g in gravity_load])
    substeps = max(_substeps(_mass(model, data, q), K, J_m, Ts) for q in [home, *poses])
    # where the floors (or a long --Ts, past which even the 15 Hz rule is) break the bounds
    notes += tuple(spring_mode_warnings(order, K, J_m, C_link, M_max, Ts))

    config_dir = config_path.parent
    config_dir.mkdir(parents=True, exist_ok=True)
    urdf_ref = _urdf_reference(urdf_text, config_dir)
    urdf_used = source
    if copy_urdf:
        if urdf_text.startswith(EXAMPLE_ROBOT_DATA_PREFIX):
            raise InputError("--copy-urdf: example-robot-data URDFs are referred to, not copied")
        target = root / "urdf" / f"{name}.urdf"
        if target.exists() and target.resolve() != source.resolve() and not force:
            raise InputError(f"{target} exists; init never overwrites a URDF (or give --force)")
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.resolve() != source.resolve():
            shutil.copyfile(source, target)
        urdf_ref = _urdf_reference(str(target), config_dir)
        urdf_used = target

    sensors, contact, press = _sensors_and_contact(model, data, home, order, K)
    cal_dir = root / "calibration" / name
    limit_notes = [
        f"  {PLACEHOLDER}: the URDF's effort {effort[i]:g} looks like a placeholder"
        if distrusted[i]
        else ""
        for i in range(len(order))
    ]
    text = _config_text(
        name, urdf_ref, Ts, order, K, J_m, C_link, limit, press, lock_values, sensors, contact,
        home, substeps, Path(os.path.relpath(cal_dir.resolve(), config_dir.resolve())).as_posix(),
        limit_notes,
    )  # fmt: skip
    atomic_write_text(config_path, text)
    try:
        SeaRobot(load_config(config_path))
    except (ConfigError, InputError) as e:  # what init wrote must load: say so, keep nothing
        config_path.unlink()
        raise InputError(f"init wrote a config that does not load ({e}); please report it") from e
    cal_dir.mkdir(parents=True, exist_ok=True)
    return InitResult(
        config=config_path,
        calibration_dir=cal_dir,
        urdf=urdf_used,
        sea_joints=tuple(order),
        locked_joints=tuple(locked),
        press_joint=order[press],
        substeps=substeps,
        notes=notes,
    )


def _classify(
    full: pin.Model, source: Path, mimics: set[str] | None = None
) -> tuple[list[str], list[str]]:
    """SEA joints (revolute/continuous, not grippers, not ``mimics``: joints with a
    ``<mimic>``) and locked ones (prismatic, grippers, mimics). A robot whose every revolute
    joint is named like a gripper's (a finger on its own: example-robot-data's finger_edu)
    gets them as SEA joints."""
    sea, locked, gripper_like = [], [], []
    for jid in range(1, full.njoints):
        jn = str(full.names[jid])
        short = full.joints[jid].shortname()
        if "FreeFlyer" in short or "Planar" in short:
            raise InputError(
                f"{source}: joint '{jn}' is a floating or planar base; init configures "
                "fixed-base arms (build the config by hand for a mobile base)"
            )
        revolute = "RevoluteUnbounded" in short or short.startswith("JointModelR")
        if revolute and not _GRIPPER.search(jn) and jn not in (mimics or set()):
            sea.append(jn)
        else:
            locked.append(jn)
            if revolute and jn not in (mimics or set()):
                gripper_like.append(jn)
    if not sea and gripper_like:
        return gripper_like, [j for j in locked if j not in gripper_like]
    if not sea:
        raise InputError(f"{source}: no revolute joint to make an SEA joint of")
    return sea, locked


def _select(
    full: pin.Model,
    source: Path,
    sea: list[str],
    locked: list[str],
    *,
    tip: str | None,
    joints: list[str] | None,
) -> tuple[list[str], list[str]]:
    """The SEA joints the user chose (``tip``: those on the chain from the root to that link;
    ``joints``: by name), in the model's order; every other joint is locked."""
    if tip is not None and joints is not None:
        raise InputError("init: give --tip or --joints, not both")
    if tip is not None:
        links = [str(f.name) for f in full.frames if f.type == pin.FrameType.BODY]
        if tip not in links:
            ends = sorted(set(links) - {str(full.frames[f.parentFrame].name) for f in full.frames})
            raise InputError(
                f"{source}: --tip {tip!r} is not a link of the URDF; its chains end at: "
                + ", ".join(ends)
            )
        chain, jid = set(), full.frames[full.getFrameId(tip, pin.FrameType.BODY)].parentJoint
        while jid > 0:
            chain.add(str(full.names[jid]))
            jid = full.parents[jid]
        chosen = [j for j in sea if j in chain]
        if not chosen:
            raise InputError(
                f"{source}: --tip {tip!r}: no revolute joint between the URDF's root and that "
                f"link could be an SEA joint (the candidates: {', '.join(sea)})"
            )
    else:
        assert joints is not None
        unknown = [j for j in joints if j not in sea]
        if unknown:
            raise InputError(
                f"{source}: --joints {','.join(unknown)}: not a joint that can be an SEA joint "
                f"(allowed: the revolute, non-gripper, non-mimic joints {', '.join(sea)})"
            )
        chosen = [j for j in sea if j in joints]
    return chosen, locked + [j for j in sea if j not in chosen]


def _max_gravity_torque(model: pin.Model, data: pin.Data, poses: list[FloatArray]) -> FloatArray:
    """Largest |g(q)| per joint over the poses [N·m]."""
    out = np.zeros(model.nv)
    for q in poses:
        out = np.maximum(out, np.abs(pin.computeGeneralizedGravity(model, data, q)))
    return out


def _mass(model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
    M = pin.crba(model, data, q)
    return np.asarray(np.triu(M) + np.triu(M, 1).T, float)


def _max_inertia(model: pin.Model, data: pin.Data, poses: list[FloatArray]) -> FloatArray:
    """Largest diagonal M_jj(q) per joint over the poses [kg·m²]: the inertia joint j's
    spring carries when the motor is held (the other joints locked)."""
    return np.max([np.diag(_mass(model, data, q)) for q in poses], axis=0)


def implausible_values(
    robot: SeaRobot, *, mode_ratio: float = 3.0, min_accel: float = 5.0
) -> list[str]:
    """Warnings for SEA values a real robot is unlikely to have (``sea-multilink check``):

    - a joint whose lowest locked-motor link mode over the workspace, sqrt(K_j / max_q
      M_jj(q)), is more than ``mode_ratio`` times below the median of the joints' (a K
      derived from one pose, e.g. an upright arm's base joint);
    - a joint whose URDF limits leave it less than twice the force step's touch angle of
      motion (double_pendulum.urdf of example-robot-data: lower = upper = 0);
    - a torque limit below the largest gravity torque over the workspace (the joint cannot
      hold the arm everywhere), or one that leaves less than ``min_accel`` [rad/s²] for
      accelerating the joint's largest inertia on top of it;
    - :func:`spring_mode_warnings`: a spring mode near the sampling rate, a J_m far from
      init's rule.

    The workspace is :func:`workspace_poses` within the URDF limits, plus home."""
    model = robot.model
    data = model.createData()
    lo = np.where(robot.q_lower > -1e10, robot.q_lower, -math.pi)
    hi = np.where(robot.q_upper < 1e10, robot.q_upper, math.pi)
    poses = [np.asarray(home_pose(robot), float), *workspace_poses(lo, hi)]
    M_max = _max_inertia(model, data, poses)
    gravity = _max_gravity_torque(model, data, poses)
    mode_hz = np.sqrt(robot.K / M_max) / (2 * math.pi)
    out = [
        f"joint '{robot.joint_names[j]}': the URDF's limits [{robot.q_lower[j]:g}, "
        f"{robot.q_upper[j]:g}] rad leave it {robot.q_upper[j] - robot.q_lower[j]:.3g} rad of "
        f"motion (placeholder limits?): no experiment can move it (the force step presses by "
        f"turning a joint {_TOUCH_ANGLE:g} rad); give the joint's real <limit> in the URDF"
        for j in range(robot.n)
        if robot.q_upper[j] - robot.q_lower[j] < 2 * _TOUCH_ANGLE
    ]
    if robot.n > 1:
        median = float(np.median(mode_hz))
        for j in (int(i) for i in np.nonzero(mode_hz < median / mode_ratio)[0]):
            K_median = (2 * math.pi * median) ** 2 * M_max[j]
            out.append(
                f"joint '{robot.joint_names[j]}': K = {robot.K[j]:g} N·m/rad puts its link mode "
                f"at {mode_hz[j]:.2g} Hz where its inertia is largest ({M_max[j]:.3g} kg·m²), "
                f"{median / mode_hz[j]:.1f}x below the joints' median {median:.2g} Hz "
                f"(K = {K_median:.2g} N·m/rad would put it there): a spring that soft rings "
                "within the 10 Hz band the identification and calibration filters keep"
            )
    for j in range(robot.n):
        if robot.torque_limit[j] < gravity[j]:
            out.append(
                f"joint '{robot.joint_names[j]}': torque_limit {robot.torque_limit[j]:g} N·m is "
                f"below its largest gravity torque over the workspace, {gravity[j]:.3g} N·m: "
                "the joint cannot hold the arm at every pose"
            )
            continue
        accel = (robot.torque_limit[j] - gravity[j]) / M_max[j]
        if accel < min_accel:
            out.append(
                f"joint '{robot.joint_names[j]}': torque_limit {robot.torque_limit[j]:g} N·m "
                f"leaves {accel:.2g} rad/s² to accelerate its largest inertia "
                f"({M_max[j]:.3g} kg·m², gravity {gravity[j]:.2f} N·m) (< {min_accel:g}): the "
                "excitation and calibration runs (up to 10 rad/s²) saturate its motor"
            )
    out += spring_mode_warnings(
        robot.joint_names, robot.K, robot.J_m, robot.C_link, M_max, robot.config.Ts
    )
    return out


def spring_mode_warnings(
    names: list[str] | tuple[str, ...],
    K: FloatArray,
    J_m: FloatArray,
    C_link: FloatArray,
    M_max: FloatArray,
    Ts: float,
) -> list[str]:
    """Warnings for a joint whose spring modes the control period Ts cannot follow, or whose
    J_m is far from init's rule (``init`` prints them as notes, ``check`` as warnings):

    - the locked-motor link mode ω_l = √(K / max_q M_jj) (its lowest value: it is at least
      that at every pose) or the locked-link motor mode ω_m = √(K / J_m) with ω·Ts above
      :data:`MODE_TS_BOUND`;
    - J_m more than :data:`JM_RULE_RATIO` times init's rule ½ max_q M_jj, or less than its
      inverse.

    Args: per joint K [N·m/rad], J_m [kg·m²], C_link [N·m·s/rad], M_max = max_q M_jj [kg·m²];
    Ts [s]."""
    out = []
    for j, name in enumerate(names):
        for label, inertia in (("link mode", float(M_max[j])), ("motor mode", float(J_m[j]))):
            w = math.sqrt(K[j] / inertia)
            if w * Ts > MODE_TS_BOUND:
                K_ok = (MODE_TS_BOUND / Ts) ** 2 * inertia
                out.append(
                    f"joint '{name}': K = {K[j]:g} N·m/rad puts its {label} (√(K/"
                    f"{'max M_jj' if label == 'link mode' else 'J_m'}), {inertia:.3g} kg·m²) at "
                    f"{w / (2 * math.pi):.3g} Hz, ω·Ts = {w * Ts:.2f} > π/4 = "
                    f"{MODE_TS_BOUND:.3g} at Ts = {Ts:g} s ({2 * math.pi / (w * Ts):.1f} samples "
                    "per period): a motor loop sampled at Ts lags it by about ω·Ts plus its "
                    "filter, and past 90° it stops damping it and can feed it, leaving the "
                    "link's own damping to hold it (docs/control.md, 'Why the held arm grows'); "
                    f"K ≤ {K_ok:.3g} N·m/rad or a shorter Ts keeps it within the bound"
                )
        rule = 0.5 * float(M_max[j])
        ratio = J_m[j] / rule
        if not (1 / JM_RULE_RATIO <= ratio <= JM_RULE_RATIO):
            zeta = C_link[j] / (2 * math.sqrt(K[j] * M_max[j]))
            what = (
                f"the motor moves about {M_max[j] / (M_max[j] + J_m[j]):.1%} of the link in "
                "the link mode, so the motor loop hardly damps it: its damping is the link's "
                f"own, ζ = {zeta:.2%} from link_viscous"
                if ratio > 1
                else f"its motor mode √(K/J_m) is {math.sqrt(1 / ratio):.0f}x the link's and "
                "sets the integration step"
            )
            out.append(
                f"joint '{name}': J_m = {J_m[j]:g} kg·m² is {ratio:.3g}x init's rule, half the "
                f"joint's largest M_jj ({rule:.3g} kg·m²; allowed {1 / JM_RULE_RATIO:g}x-"
                f"{JM_RULE_RATIO:g}x): {what}"
            )
    return out


def _substeps(M: FloatArray, K: FloatArray, J_m: FloatArray, Ts: float) -> int:
    """Substeps for ω_max · Ts / substeps ≤ 0.05, ω_max the highest mode of the linearised
    elastic-joint model: stiffness [[K, -K], [-K, K]], inertia blkdiag(M, J_m)."""
    n = len(K)
    stiff = np.block([[np.diag(K), -np.diag(K)], [-np.diag(K), np.diag(K)]])
    mass = np.block([[M, np.zeros((n, n))], [np.zeros((n, n)), np.diag(J_m)]])
    w2 = np.linalg.eigvals(np.linalg.solve(mass, stiff)).real
    omega_max = math.sqrt(max(float(w2.max()), 0.0))
    return max(2, math.ceil(omega_max * Ts / _OMEGA_STEP))


def _child_link(model: pin.Model, jid: int) -> tuple[str, pin.SE3]:
    """The first body frame a joint carries (its child link) and its placement (a copy: the
    binding's ``f.placement`` points into ``model.frames``, which ``addFrame`` reallocates;
    holding it across an ``addFrame`` read freed memory, NaN now and then)."""
    for f in model.frames:
        if f.parentJoint == jid and f.type == pin.FrameType.BODY:
            return str(f.name), pin.SE3(f.placement)
    raise InputError(f"joint '{model.names[jid]}' carries no link")


def _sensors_and_contact(
    model: pin.Model, data: pin.Data, home: FloatArray, order: list[str], K: FloatArray
) -> tuple[list[tuple[str, str, str, FloatArray]], dict[str, object], int]:
    """An accelerometer per SEA joint's child link (at its COM, at least _MIN_LEVER off the
    axis) and a contact + plate at the tip, touched when the pressing joint turns
    _TOUCH_ANGLE from home (the joint that moves the tip most)."""
    sensors = []
    for i, jn in enumerate(order):
        jid = i + 1
        link, placement = _child_link(model, jid)
        axis_joint = joint_axis(model, jid)
        # mount xyz in the link frame; the joint axis passes through the joint origin.
        com_joint = model.inertias[jid].lever
        p_joint = _lever_point(np.asarray(com_joint, float), axis_joint)
        p_link = placement.actInv(p_joint)
        sensors.append((f"acc_{link}", link, jn, p_link))
    # The tip: the COM of the last joint's body, moved out to a lever; pressed by the joint
    # that moves it most at home.
    tip_jid = model.njoints - 1
    link, placement = _child_link(model, tip_jid)
    fid = model.addFrame(
        pin.Frame("init:tip", tip_jid, pin.SE3(np.eye(3), _lever_point(
            np.asarray(model.inertias[tip_jid].lever, float), joint_axis(model, tip_jid)
        )), pin.FrameType.OP_FRAME)
    )  # fmt: skip
    data = model.createData()
    pin.computeJointJacobians(model, data, home)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    press = int(np.argmax(np.linalg.norm(J, axis=0)))
    lever = float(np.linalg.norm(J[:, press]))
    # towards the plate within the joint's range: the Z1's joint3 is at home 0.05 rad below
    # its upper limit, and a plate touched at +0.1 rad could never be reached
    side = 1.0 if home[press] + _TOUCH_ANGLE <= model.upperPositionLimit[press] else -1.0
    normal = -side * J[:, press] / lever
    q_touch = home.copy()
    q_touch[press] += side * _TOUCH_ANGLE
    pin.framesForwardKinematics(model, data, q_touch)
    position = data.oMf[fid].translation.copy()
    point_link = placement.actInv(np.array(model.frames[fid].placement.translation))
    contact = {
        "link": link,
        "point": point_link,
        "position": position,
        "normal": normal,
        "stiffness": _sig(K[press] / lever**2),  # K_env = k r² = K of the pressing joint
        "damping": _sig(0.5 / lever**2),  # 0.5 N m s/rad at the joint
    }
    return sensors, contact, press


def _config_text(
    name: str,
    urdf_ref: str,
    Ts: float,
    order: list[str],
    K: FloatArray,
    J_m: FloatArray,
    C_link: FloatArray,
    limit: FloatArray,
    press: int,
    locked: dict[str, float],
    sensors: list[tuple[str, str, str, FloatArray]],
    contact: dict[str, object],
    home: FloatArray,
    substeps: int,
    calibration: str,
    limit_notes: list[str],
) -> str:
    lines = [
        f"# {name}: written by `sea-multilink init` from {urdf_ref}.",
        f"# Every value marked {PLACEHOLDER} is a plausible stand-in derived from the URDF's",
        "# inertias: replace it with your robot's own (docs/config.md explains each key);",
        "# `sea-multilink check` lists the placeholders still here.",
        f"name: {name}",
        f"urdf: {urdf_ref}",
        f"Ts: {_num(Ts)}                    # [s] control period",
        "gravity: [0.0, 0.0, -9.81]   # [m/s^2] world frame",
        "joints:",
    ]
    for i, jn in enumerate(order):
        lines += _joint_lines(
            jn,
            float(K[i]),
            float(J_m[i]),
            float(C_link[i]),
            float(limit[i]),
            i == press,
            limit_notes[i],
        )
    if locked:
        lines.append("locked_joints:                # held at these values [rad or m]")
        lines += [f"  {jn}: {_num(v)}" for jn, v in locked.items()]
    lines.append("accelerometers:")
    for sname, link, jn, p in sensors:
        lines += [
            f"  - name: {sname}",
            f"    link: {link}",
            f"    joint: {jn}",
            f"    mount: {{xyz: {_vec(p)}, rpy: [0.0, 0.0, 0.0]}}   # in the link frame "
            f"{PLACEHOLDER}: where it is mounted",
            "    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)",
            f"    noise: 0.02                  # [m/s^2] std per axis  {PLACEHOLDER}: datasheet",
            "    range: 39.2266               # [m/s^2] = 4 g",
            "    resolution: 0.000196133      # [m/s^2]",
            "    rate: 500.0                  # [Hz]",
            "    bandwidth: 250.0             # [Hz] the low-pass cutoff",
            "    filter_order: 1              # its Butterworth order (1 or 2): datasheet",
        ]
    c = contact
    lines += [
        "contacts:                      # the plate the seven-stage experiment presses "
        f"(joint {order[press]})",
        "  - name: plate",
        f"    link: {c['link']}",
        f"    point: {_vec(c['point'])}   # [m] in the link frame",  # type: ignore[arg-type]
        "    plate:",
        f"      position: {_vec(c['position'])}",  # type: ignore[arg-type]
        f"      normal: {_vec(c['normal'])}",  # type: ignore[arg-type]
        f"    stiffness: {_num(float(c['stiffness']))}   # [N/m]  {PLACEHOLDER}",  # type: ignore[arg-type]
        f"    damping: {_num(float(c['damping']))}     # [N s/m]",  # type: ignore[arg-type]
        f"home: {_vec(home)}   # [rad] the scenarios' start pose, in the order of joints",
        "sim:",
        f"  substeps: {substeps}                  # from the highest elastic mode (docs/config.md)",
        "  seed: 0",
        f"calibration: {calibration}   # identify and calibrate write here; every command reads it",
    ]
    return "\n".join(lines) + "\n"


def copy_bundled(
    name: str, source: str, directory: str | Path = ".", *, force: bool = False
) -> InitResult:
    """A user's own copy of a bundled robot's config, in the ``init`` layout: the same values,
    ``calibration:`` pointing to DIR/calibration/NAME/ (empty: the user's results go there),
    a bundled URDF copied to DIR/urdf/NAME.urdf (example-robot-data ones referred to)."""
    _check_name(name)
    root = Path(directory)
    config_path = root / "configs" / f"{name}.yaml"
    if config_path.exists() and not force:
        raise InputError(
            f"{config_path} exists; init never overwrites a config (give another name, another "
            "--dir, or --force to replace it)"
        )
    bundled = load_config(bundled_config_path(source))
    urdf_ref = bundled.urdf
    if not urdf_ref.startswith(EXAMPLE_ROBOT_DATA_PREFIX):
        target = root / "urdf" / f"{name}.urdf"
        target.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(target, resolve_urdf(bundled).read_text(encoding="utf-8"))
        urdf_ref = "../urdf/" + target.name
    cal_dir = root / "calibration" / name
    out, seen = [], set()
    for line in bundled_config_path(source).read_text(encoding="utf-8").splitlines():
        key = line.split(":", 1)[0] if line and not line[0].isspace() else ""
        if key in ("name", "urdf", "calibration"):
            value = {"name": name, "urdf": urdf_ref, "calibration": f"../calibration/{name}"}[key]
            line = f"{key}: {value}"
            seen.add(key)
        out.append(line)
    if "calibration" not in seen:
        out.append(f"calibration: ../calibration/{name}   # identify and calibrate write here")
    config_path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(config_path, "\n".join(out) + "\n")
    cal_dir.mkdir(parents=True, exist_ok=True)
    robot = SeaRobot(load_config(config_path))
    return InitResult(
        config=config_path,
        calibration_dir=cal_dir,
        urdf=robot.urdf_path,
        sea_joints=robot.joint_names,
        locked_joints=tuple(robot.config.locked_joints),
        press_joint=robot.joint_names[press_joint(robot)] if robot.contact_names else "(none)",
        substeps=robot.config.sim.substeps,
    )


def press_joint(robot: SeaRobot, contact: int = 0, q: FloatArray | None = None) -> int:
    """Index of the joint that the seven-stage experiment and the force steps press
    ``contact`` with: the one that moves the contact point most along its plate's normal at
    ``q`` (default: the config's home pose), the rule of
    ``experiments.scenarios.contact_angle``."""
    q = home_pose(robot) if q is None else q
    normal = np.asarray(robot.config.contacts[contact].plate.normal, dtype=float)
    n_J = (normal / np.linalg.norm(normal)) @ robot.contact_jacobian(q, contact)
    return int(np.argmax(np.abs(n_J)))


def _check_name(name: str) -> None:
    if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*", name):
        raise InputError(
            f"robot name {name!r} is not allowed: use letters, digits, '_', '-', '.' (it names "
            "files)"
        )


def placeholders(path: str | Path) -> list[tuple[int, str]]:
    """Lines of a config file still marked ``# PLACEHOLDER``: (line number, the line)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return []
    return [
        (i, line.split("#")[0].strip() or line.strip())
        for i, line in enumerate(text.splitlines(), start=1)
        if PLACEHOLDER in line and not line.lstrip().startswith("#")
    ]
