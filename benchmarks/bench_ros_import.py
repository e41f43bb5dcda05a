"""Cost of importing a ROS 2 recording, beside rosbags' own read + deserialise as the anchor.

    python benchmarks/bench_ros_import.py [--seconds 60]

Writes a rosbag2 (mcap storage) and a plain MCAP of the paper rig's topics (tests/ros_recordings.py:
JointState and Float64MultiArray at 500 Hz, Imu at 500 Hz, WrenchStamped at 100 Hz) for a
synthetic motion of the given length, then times, best of three:
  - anchor: rosbags' AnyReader reading and deserialising every message (nothing else);
  - import: import_recording (read, extract, stamps onto the grid, report);
and prints µs per message and the projected import time of one hour. Not a test: nothing is
asserted.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from ros_recordings import rig_messages, write_recording

from sea_multilink import SeaRobot
from sea_multilink.log import SeaLog
from sea_multilink.ros_import import import_recording

MAP = Path(__file__).resolve().parents[1] / "examples" / "paper_rig_ros_map.yaml"


def synthetic_log(robot: SeaRobot, seconds: float) -> SeaLog:
    Ts = robot.config.Ts
    n = round(seconds / Ts)
    t = np.arange(n) * Ts
    q = 0.5 * np.sin(2 * t)[:, None]
    acc = np.stack([-9.7 + 0.1 * np.sin(t), 1.4 + 0 * t, 0.1 * np.cos(t)], axis=1)[:, None]
    ref = np.full((n, 1), np.nan)
    ref[::5, 0] = np.sin(t[::5])
    return SeaLog(t, robot.joint_names, robot.sensor_names, q, q + 0.01, 2 * q, acc, ref)


def best_of(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def anchor(path: Path) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([path], default_typestore=get_typestore(Stores.LATEST)) as r:
        for conn, _t, data in r.messages():
            r.deserialize(data, conn.msgtype)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    args = ap.parse_args()
    robot = SeaRobot.from_yaml("paper_rig")
    log = synthetic_log(robot, args.seconds)
    msgs = rig_messages(log)
    print(f"{args.seconds:g} s of the paper rig: {len(msgs)} messages, {log.n_ticks} ticks")
    print(f"{'recording':<12} {'anchor [µs/msg]':>16} {'import [µs/msg]':>16} {'1 h [min]':>10}")
    with tempfile.TemporaryDirectory() as d:
        for form in ("mcap", "sqlite3", "plain-mcap"):
            path = write_recording(Path(d) / form, msgs, form)
            a = best_of(lambda p=path: anchor(p)) / len(msgs) * 1e6
            i = best_of(lambda p=path: import_recording(p, robot, MAP)) / len(msgs) * 1e6
            per_hour = i * 1e-6 * len(msgs) * 3600 / args.seconds / 60
            print(f"{form:<12} {a:>16.1f} {i:>16.1f} {per_hour:>10.1f}")


if __name__ == "__main__":
    main()
