"""Write real ROS 2 recordings of a log, for the import tests (and as a recipe for rig loggers).

Three forms: a rosbag2 directory with sqlite3 or mcap storage (rosbags' writer) and a plain MCAP
file written by the MCAP project's own ROS 2 writer (mcap-ros2-support), an implementation
independent of rosbags. The topics are those of examples/paper_rig_ros_map.yaml:

    /joint_states   JointState  [joint, motor/joint] positions: q and the motor's own angle θ·N
    /motor_torque   Float64MultiArray  τ_m / N (no header: the log time carries the time)
    /imu            Imu (frame_id acc) linear_acceleration in g
    /torque_sensor  WrenchStamped  force.y = τ_ext_ref / 0.5 m
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sea_multilink.log import SeaLog
from sea_multilink.ros_import.mapping import G0

BASE_NS = 1_765_000_000_123_456_789  # a wall-clock epoch, not on a 2 ms boundary
GEAR = 100.0
LEVER = 0.5


@dataclass
class Message:
    topic: str
    msgtype: str
    log_time: int  # [ns]
    fields: dict[str, Any]


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _header(ns: int, frame_id: str = "") -> dict[str, Any]:
    return {"stamp": _stamp(ns), "frame_id": frame_id}


def rig_messages(
    log: SeaLog,
    *,
    imu_every: int = 1,
    torque_latency_ns: int = 300_000,
    drop: dict[str, float] | None = None,
    swap_imu: tuple[int, ...] = (),
    duplicate_imu: tuple[int, ...] = (),
    joint_every: int = 1,
) -> list[Message]:
    """The messages of a paper_rig log, in log-time order.

    Args:
        imu_every: publish every n-th accelerometer sample (a rate mismatch).
        torque_latency_ns: the motor-torque message is recorded this long after its tick.
        drop: topic -> time [s of log.t] after which the topic publishes nothing more.
        swap_imu: tick indices k whose Imu message is recorded after tick k+1's (each keeps
            its own header stamp: out-of-order stamps, as a recorder with two queues makes).
        duplicate_imu: tick indices whose Imu message is recorded twice.
        joint_every: publish /joint_states every n-th tick.

    A log with gyro columns puts them in the Imu's ``angular_velocity`` in deg/s (zeros
    otherwise).
    """
    drop = drop or {}
    stamps = [BASE_NS + round(t * 1e9) for t in log.t]
    out: list[Message] = []

    def alive(topic: str, k: int) -> bool:
        return topic not in drop or log.t[k] < drop[topic]

    imu_log_time = [ns + 1000 for ns in stamps]
    for k in swap_imu:
        imu_log_time[k], imu_log_time[k + 1] = imu_log_time[k + 1] + 1, imu_log_time[k] + 1
    for k, ns in enumerate(stamps):
        if k % joint_every == 0 and alive("/joint_states", k):
            out.append(
                Message("/joint_states", "sensor_msgs/msg/JointState", ns, {
                    "header": _header(ns),
                    "name": ["joint", "motor/joint"],
                    "position": [float(log.q[k, 0]), float(log.theta[k, 0] * GEAR)],
                    "velocity": [],
                    "effort": [],
                })
            )  # fmt: skip
        if alive("/motor_torque", k):
            out.append(
                Message("/motor_torque", "std_msgs/msg/Float64MultiArray",
                        ns + torque_latency_ns, {
                    "layout": {"dim": [], "data_offset": 0},
                    "data": [float(log.tau_m[k, 0] / GEAR)],
                })
            )  # fmt: skip
        a = log.acc[k, 0]
        w = np.degrees(log.gyro[k, 0]) if log.gyro is not None else np.zeros(3)
        if np.all(np.isfinite(a)) and k % imu_every == 0 and alive("/imu", k):
            imu = Message("/imu", "sensor_msgs/msg/Imu", imu_log_time[k], {
                "header": _header(ns, "acc"),
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                "orientation_covariance": [-1.0] + [0.0] * 8,
                "angular_velocity": {"x": w[0], "y": w[1], "z": w[2]},
                "angular_velocity_covariance": [0.0] * 9,
                "linear_acceleration": {"x": a[0] / G0, "y": a[1] / G0, "z": a[2] / G0},
                "linear_acceleration_covariance": [0.0] * 9,
            })  # fmt: skip
            out.append(imu)
            if k in duplicate_imu:
                out.append(Message(imu.topic, imu.msgtype, imu.log_time + 10, imu.fields))
        r = log.tau_ext_ref[k, 0] if log.tau_ext_ref is not None else np.nan
        if np.isfinite(r) and alive("/torque_sensor", k):
            out.append(
                Message("/torque_sensor", "geometry_msgs/msg/WrenchStamped", ns + 2000, {
                    "header": _header(ns, "plate_sensor"),
                    "wrench": {
                        "force": {"x": 0.0, "y": float(r / LEVER), "z": 0.0},
                        "torque": {"x": 0.0, "y": 0.0, "z": 0.0},
                    },
                })
            )  # fmt: skip
    out.sort(key=lambda m: m.log_time)
    return out


def _to_rosbags(typestore: Any, msgtype: str, value: Any) -> Any:
    """A nested dict as a rosbags message object (arrays of numbers as float64 arrays)."""
    from rosbags.interfaces import Nodetype

    cls = typestore.types[msgtype]
    kwargs = {}
    for name, (node, detail) in typestore.fielddefs[msgtype][1]:
        v = value[name]
        if node == Nodetype.NAME:
            kwargs[name] = _to_rosbags(typestore, detail, v)
        elif node in (Nodetype.SEQUENCE, Nodetype.ARRAY) and detail[0][1][0] != "string":
            kwargs[name] = np.asarray(v, dtype=np.float64)
        else:
            kwargs[name] = v
    return cls(**kwargs)


def write_rosbag2(path: Path, messages: list[Message], storage: str = "sqlite3") -> Path:
    """A rosbag2 directory with rosbags' writer (``storage``: sqlite3 or mcap)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.LATEST)
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns: dict[str, Any] = {}
        for m in messages:
            if m.topic not in conns:
                conns[m.topic] = w.add_connection(m.topic, m.msgtype, typestore=ts)
            data = ts.serialize_cdr(_to_rosbags(ts, m.msgtype, m.fields), m.msgtype)
            w.write(conns[m.topic], m.log_time, data)
    return path


def write_plain_mcap(path: Path, messages: list[Message]) -> Path:
    """A plain MCAP file (no metadata.yaml) with the MCAP project's ROS 2 writer."""
    from mcap_ros2.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.LATEST)  # only for the .msg text of the schemas
    with open(path, "wb") as f:
        w = Writer(f)
        schemas: dict[str, Any] = {}
        for m in messages:
            if m.msgtype not in schemas:
                text = ts.generate_msgdef(m.msgtype, ros_version=2)[0]
                schemas[m.msgtype] = w.register_msgdef(m.msgtype, text)
            w.write_message(
                topic=m.topic,
                schema=schemas[m.msgtype],
                message=m.fields,
                log_time=m.log_time,
                publish_time=m.log_time,
            )
        w.finish()
    return path


def write_rosbag1(path: Path, messages: list[Message]) -> Path:
    """A ROS 1 bag (rosbags' rosbag1 writer, ROS 1 Noetic message definitions; a ROS 1
    header has a ``seq``, set to 0)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    with Writer(path) as w:
        conns: dict[str, Any] = {}
        for m in messages:
            fields = dict(m.fields)
            if "header" in fields:
                fields["header"] = {**fields["header"], "seq": 0}
            if m.topic not in conns:
                conns[m.topic] = w.add_connection(m.topic, m.msgtype, typestore=ts)
            data = ts.serialize_ros1(_to_rosbags(ts, m.msgtype, fields), m.msgtype)
            w.write(conns[m.topic], m.log_time, data)
    return path


def write_recording(path: Path, messages: list[Message], form: str) -> Path:
    """``form``: 'sqlite3', 'mcap' (rosbag2 directories), 'plain-mcap' (a .mcap file) or
    'ros1' (a ROS 1 .bag file)."""
    if form == "plain-mcap":
        return write_plain_mcap(path.with_suffix(".mcap"), messages)
    if form == "ros1":
        return write_rosbag1(path.with_suffix(".bag"), messages)
    return write_rosbag2(path, messages, form)


def main(argv: list[str] | None = None) -> Path:
    """``python tests/ros_recordings.py OUT [--form F] [--seconds S] [--imu-every N]
    [--drop TOPIC=T ...] [--swap-imu K ...]``: a recording of a simulated paper_rig
    seven-stage run (the source of the examples in docs/import.md)."""
    import argparse
    import dataclasses

    from sea_multilink import SeaRobot
    from sea_multilink.experiments.scenarios import run_scenario, seven_stage

    p = argparse.ArgumentParser(description=main.__doc__)
    p.add_argument("out", type=Path)
    p.add_argument("--form", choices=["sqlite3", "mcap", "plain-mcap"], default="mcap")
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--imu-every", type=int, default=1)
    p.add_argument("--drop", nargs="*", default=[], metavar="TOPIC=T")
    p.add_argument("--swap-imu", nargs="*", type=int, default=[], metavar="K")
    p.add_argument("--duplicate-imu", nargs="*", type=int, default=[], metavar="K")
    args = p.parse_args(argv)
    robot = SeaRobot.from_yaml("paper_rig")
    sc = dataclasses.replace(seven_stage(robot), duration=args.seconds)
    log = run_scenario(robot, sc, seed=args.seed).log
    drop = {d.split("=")[0]: float(d.split("=")[1]) for d in args.drop}
    msgs = rig_messages(
        log,
        imu_every=args.imu_every,
        drop=drop,
        swap_imu=tuple(args.swap_imu),
        duplicate_imu=tuple(args.duplicate_imu),
    )
    path = write_recording(args.out, msgs, args.form)
    print(f"{path}: {len(msgs)} messages, {args.seconds:g} s of paper_rig seven-stage")
    return path


if __name__ == "__main__":
    main()
