"""``import``: a ROS 2 recording (rosbag2 directory with sqlite3 or mcap storage, or a plain
MCAP file) to a log, through a mapping file (docs/import.md); ``recording-info``: what a mapping
can use in a recording (topics, types, numeric fields)."""

from __future__ import annotations

import argparse
from typing import Any

from sea_multilink.cli.guards import add_force, check_outputs, config_ref
from sea_multilink.log import meta_path, write_log
from sea_multilink.progress import progress_bar
from sea_multilink.robot import SeaRobot
from sea_multilink.ros_import import describe_recording, import_recording, load_mapping


def cmd_import(args: argparse.Namespace) -> int:
    robot = SeaRobot.from_yaml(args.config)
    mapping = load_mapping(args.map)
    # before reading a possibly long recording: the log and its side file can be written
    check_outputs(
        [("--out", args.out)], [args.recording, args.map], robots=[robot], force=args.force
    )
    update, close = progress_bar(not args.quiet, "import")
    try:
        result = import_recording(args.recording, robot, mapping, hold=args.hold, progress=update)
    finally:
        close()
    meta = result.meta(
        robot=robot.config.name,
        config=config_ref(args.config),
        imported_from=str(args.recording),
        mapping=str(args.map),
    )
    path = write_log(args.out, result.log, meta=meta)
    print(result.report.format())
    print(f"log: {path} (metadata: {meta_path(path)})")
    return 0


def cmd_recording_info(args: argparse.Namespace) -> int:
    info = describe_recording(args.recording)
    ns = info["start_ns"]
    print(
        f"{info['path']}: {len(info['topics'])} topics, {info['duration_ns'] * 1e-9:.3f} s from "
        f"log time {ns // 10**9}.{ns % 10**9:09d} s"
    )
    for topic, t in info["topics"].items():
        head = "header" if t["header"] else "no header: stamp: log"
        print(f"{topic}  {t['type']}  {t['messages']} messages  ({head})")
        if "names" in t:
            print(f"    names (first message): {', '.join(t['names'])}")
        kinds = {"scalar": "number", "sequence": "array", "vector3": "3-vector"}
        for path, kind in t["fields"].items():
            print(f"    {path}  [{kinds[kind]}]")
    return 0


def register(sub: Any) -> None:
    """Add ``import`` and ``recording-info``."""
    p = sub.add_parser(
        "import",
        help="a ROS 2 bag or MCAP file to a log (needs: pip install 'sea-multilink[ros]')",
        description="Read a rosbag2 directory (sqlite3 or mcap storage), a .mcap or a .db3 "
        "file, put the topics the mapping names on the robot's Ts grid by their stamps and "
        "write a log (docs/import.md). Prints what it found: rates, gaps, duplicate and "
        "out-of-order stamps.",
    )
    p.add_argument("recording", help="rosbag2 directory, .mcap or .db3 file")
    p.add_argument("--config", required=True, help="robot YAML or bundled name")
    p.add_argument("--map", required=True, help="mapping YAML (docs/import.md)")
    p.add_argument("--out", required=True, help="log CSV to write (never one of the inputs)")
    p.add_argument(
        "--hold",
        action="store_true",
        help="a tick without a q, theta or tau_m sample repeats the previous value (counted) "
        "instead of an empty cell (the default: no sample, counted; the estimators predict "
        "through it)",
    )
    add_force(p, "the log and its side file")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_import)

    info = sub.add_parser(
        "recording-info",
        help="topics, types and numeric fields of a ROS 2 bag or MCAP file (to write a mapping)",
    )
    info.add_argument("recording", help="rosbag2 directory, .mcap or .db3 file")
    info.set_defaults(func=cmd_recording_info)
