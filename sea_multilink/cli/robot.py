"""``init`` (a config for a user's robot from its URDF), ``check`` (a robot config and its URDF)
and ``log-info`` (a log, optionally against a robot)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from sea_multilink.cli.guards import add_ts_tolerance, checked_log
from sea_multilink.config import bundled_names, faster_than_the_loop
from sea_multilink.errors import InputError
from sea_multilink.log import gap_report, read_log, read_meta
from sea_multilink.robot import SeaRobot
from sea_multilink.scaffold import (
    SPRING_TORQUE_STEP,
    copy_bundled,
    implausible_values,
    init_robot,
    link_encoder_bits,
    placeholders,
)

#: init's control period when --Ts is not given [s] (the paper's rig, section 5).
DEFAULT_TS = 0.002


def cmd_init(args: argparse.Namespace) -> int:
    if (args.urdf is None) == (args.source is None):
        raise InputError("init: give exactly one of --urdf PATH and --from BUNDLED_ROBOT")
    if args.source is not None:
        options = (
            ("--Ts", args.Ts), ("--copy-urdf", args.copy_urdf or None), ("--tip", args.tip),
            ("--joints", args.joints),
        )  # fmt: skip
        given = [o for o, v in options if v]
        if given:  # copy_bundled copies the config as it is: the option would be ignored
            raise InputError(
                f"init --from {args.source}: {' and '.join(given)} apply to --urdf only; the copy "
                f"keeps {args.source}'s values (Ts, substeps, sensor rates chosen together): edit "
                "them in the copy"
            )
        res = copy_bundled(args.name, args.source, args.dir, force=args.force)
    else:
        Ts = DEFAULT_TS if args.Ts is None else args.Ts
        joints = None if args.joints is None else [j.strip() for j in args.joints.split(",")]
        res = init_robot(
            args.name, args.urdf, args.dir, copy_urdf=args.copy_urdf, Ts=Ts, force=args.force,
            tip=args.tip, joints=joints,
        )  # fmt: skip
    print(f"wrote {res.config} (URDF {res.urdf})")
    print(f"  SEA joints {list(res.sea_joints)}; locked {list(res.locked_joints) or 'none'}")
    print(f"  seven-stage presses with joint '{res.press_joint}'; substeps {res.substeps}")
    print(f"  identify and calibrate write to {res.calibration_dir}/, which the config reads")
    for note in res.notes:
        print(f"  note: {note}")
    left = placeholders(res.config)
    if left:
        print(f"  {len(left)} values are PLACEHOLDERs: replace them with your robot's own")
    print(f"next: sea-multilink check {res.config}")
    return 0


#: |g| outside this range [m/s²] is not Earth's gravity (9.78-9.83 from the equator to the
#: poles): ``check`` warns (written in g? with the sign of a robot hung from the ceiling?).
EARTH_GRAVITY = (9.7, 9.9)


def cmd_check(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config)
    print(robot)
    g = float(np.linalg.norm(robot.config.gravity))
    if not EARTH_GRAVITY[0] <= g <= EARTH_GRAVITY[1]:
        print(
            f"warning: {robot.config.path or robot.config.name}, key 'gravity': "
            f"{list(robot.config.gravity)} has |g| = {g:.4g} m/s², not Earth's 9.81 (gravity "
            "is in m/s² in the world frame, [0, 0, -9.81] for a base on the floor); every model "
            "term and sensor reading uses it",
            file=sys.stderr,
        )
    if robot.calibration is not None:
        print(robot.calibration.describe())
    left = placeholders(robot.config.path) if robot.config.path else []
    if left:
        print(
            f"warning: {len(left)} values in {robot.config.path} are still marked PLACEHOLDER "
            "(written by init; replace them with the robot's own):",
            file=sys.stderr,
        )
        for line, text in left:
            print(f"  line {line}: {text}", file=sys.stderr)
    for w in implausible_values(robot):
        print(f"warning: {robot.config.path or robot.config.name}, {w}", file=sys.stderr)
    print(f"URDF: {robot.urdf_path}")
    Ts = robot.config.Ts
    for key, rate in faster_than_the_loop(robot.config):
        print(
            f"warning: {robot.config.path or robot.config.name}, key '{key}': {rate:g} Hz is "
            f"above the control rate 1/Ts = {1 / Ts:g} Hz; a log holds at most one sample per "
            f"tick, so this sensor is simulated and logged at {1 / Ts:g} samples/s (give its "
            "rate as logged, at most 1/Ts, or a smaller Ts)",
            file=sys.stderr,
        )
    print(f"Ts = {Ts} s, internal step {Ts / robot.config.sim.substeps:.3g} s")
    for i, name in enumerate(robot.joint_names):
        count = robot.K[i] * robot.link_encoder_step[i]
        coarse = count > SPRING_TORQUE_STEP * robot.torque_limit[i]
        print(
            f"  {name}: K={robot.K[i]:g} N·m/rad J_m={robot.J_m[i]:g} kg·m² f_v={robot.f_v[i]:g} "
            f"f_c={robot.f_c[i]:g} C_link={robot.C_link[i]:g} gear={robot.gear_ratio[i]:g}; "
            f"one link-encoder count stands for {count:.3g} N·m of spring torque (K Δq, "
            f"{count / robot.torque_limit[i]:.2%} of the torque limit"
            + (
                f"; above {SPRING_TORQUE_STEP:.1%}: a force loop on this joint is quantised at "
                "about that level, docs/control.md, 'The Talos left arm', and "
                f"{link_encoder_bits(robot.K[i], robot.torque_limit[i])} bits would meet it)"
                if coarse
                else ")"
            )
        )
    return 0


def cmd_log_info(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config, calibrated=False) if args.config else None
    log = read_log(args.log, robot, ts_tolerance=args.ts_tolerance)
    print(
        f"{args.log}: {len(log.t)} ticks, t = {log.t[0]:.4f}..{log.t[-1]:.4f} s, "
        f"joints {list(log.joint_names)}, accelerometers {list(log.sensor_names)}, "
        f"reference torque {'yes' if log.tau_ext_ref is not None else 'no'}, "
        f"ground truth {'yes' if log.truth is not None else 'no'}"
    )
    gaps = gap_report(log)
    for line in gaps.lines():
        print(line)
    if not gaps.lost and not gaps.missing:
        print("every tick has its q, theta and tau_m samples")
    meta = read_meta(args.log)
    if meta:
        print(f"metadata: scenario {meta.get('scenario')}, seed {meta.get('seed')}")
    if robot is not None:  # what estimate, calibrate and identify would refuse (exit 2)
        checked_log(robot, log, args.log, unwrap=False)
        print("units and encoder directions: no mistake found")
    return 0


def register(sub: Any) -> None:
    """Add ``init``, ``check`` and ``log-info``."""
    init = sub.add_parser(
        "init",
        help="write configs/NAME.yaml and calibration/NAME/ for a robot from its URDF",
        description="Write DIR/configs/NAME.yaml (every movable joint an SEA joint or locked, an "
        "accelerometer per moving link, a contact and plate for the seven-stage experiment, "
        "PLACEHOLDER values to replace) and DIR/calibration/NAME/, which identify and calibrate "
        "write to and every command reads.",
    )
    init.add_argument("name", help="the robot's name")
    init.add_argument(
        "--urdf", default=None,
        help="URDF file, or example-robot-data:<robot>_description/urdf/<file>.urdf",
    )  # fmt: skip
    init.add_argument(
        "--from", dest="source", default=None, choices=bundled_names(),
        help="start from a bundled robot's config instead of a URDF",
    )  # fmt: skip
    init.add_argument("--dir", default=".", help="where configs/, urdf/, calibration/ go")
    init.add_argument(
        "--copy-urdf", action="store_true", help="copy the URDF to DIR/urdf/ (default: refer to it)"
    )
    init.add_argument(
        "--Ts",
        type=float,
        default=None,
        help=f"control period [s] (default {DEFAULT_TS}; --urdf only)",
    )
    init.add_argument(
        "--tip", default=None, metavar="LINK",
        help="SEA joints only on the chain from the root to LINK (one arm of a two-armed robot, "
        "one leg); the other joints are locked (--urdf only)",
    )  # fmt: skip
    init.add_argument(
        "--joints", default=None, metavar="NAME,NAME",
        help="SEA joints only these; the other joints are locked (--urdf only)",
    )  # fmt: skip
    init.add_argument("--force", action="store_true", help="replace an existing config")
    init.set_defaults(func=cmd_init)

    check = sub.add_parser("check", help="validate a robot config and print it")
    check.add_argument("config")
    check.set_defaults(func=cmd_check)

    info = sub.add_parser("log-info", help="read and validate a log")
    info.add_argument("log")
    info.add_argument("--config", default=None, help="check the columns against this robot")
    add_ts_tolerance(info)
    info.set_defaults(func=cmd_log_info)
