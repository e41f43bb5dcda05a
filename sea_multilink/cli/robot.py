"""``check`` (a robot config and its URDF) and ``log-info`` (a log, optionally against a robot)."""

from __future__ import annotations

import argparse
from typing import Any

from sea_multilink.log import read_log, read_meta
from sea_multilink.robot import SeaRobot


def cmd_check(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config)
    print(robot)
    print(f"URDF: {robot.urdf_path}")
    Ts = robot.config.Ts
    print(f"Ts = {Ts} s, internal step {Ts / robot.config.sim.substeps:.3g} s")
    for i, name in enumerate(robot.joint_names):
        print(
            f"  {name}: K={robot.K[i]:g} N·m/rad J_m={robot.J_m[i]:g} kg·m² f_v={robot.f_v[i]:g} "
            f"f_c={robot.f_c[i]:g} C_link={robot.C_link[i]:g} gear={robot.gear_ratio[i]:g}"
        )
    return 0


def cmd_log_info(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config) if args.config else None
    log = read_log(args.log, robot)
    print(
        f"{args.log}: {len(log.t)} ticks, t = {log.t[0]:.4f}..{log.t[-1]:.4f} s, "
        f"joints {list(log.joint_names)}, accelerometers {list(log.sensor_names)}, "
        f"reference torque {'yes' if log.tau_ext_ref is not None else 'no'}, "
        f"ground truth {'yes' if log.truth is not None else 'no'}"
    )
    meta = read_meta(args.log)
    if meta:
        print(f"metadata: scenario {meta.get('scenario')}, seed {meta.get('seed')}")
    return 0


def register(sub: Any) -> None:
    """Add ``check`` and ``log-info``."""
    check = sub.add_parser("check", help="validate a robot config and print it")
    check.add_argument("config")
    check.set_defaults(func=cmd_check)

    info = sub.add_parser("log-info", help="read and validate a log")
    info.add_argument("log")
    info.add_argument("--config", default=None, help="check the columns against this robot")
    info.set_defaults(func=cmd_log_info)
