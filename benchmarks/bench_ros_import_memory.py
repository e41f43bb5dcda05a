"""Peak memory of importing a long ROS 2 recording, beside rosbags' own read as the anchor.

    python benchmarks/bench_ros_import_memory.py [--seconds 60 300]

For each length, writes (streamed, message by message) a rosbag2 with mcap storage of an arm3
rig as a real arm records it: /joint_states (JointState, the joints in another order than the
config's, motor angles as motor/<joint>, one extra joint), /motor_torque (Float64MultiArray,
stamp: log) and /imu (three Imu frame_ids on one topic), all at 500 Hz (5 messages per tick).
Then, each in a fresh process, its peak resident memory (ru_maxrss):
  - anchor: the same imports, then rosbags' AnyReader reading and deserialising every message;
  - import: ``sea-multilink import`` of it (read, grid, report, the log CSV written).
Prints both and the growth per hour of recording from the two lengths. Not a test.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MAP = """stamp: header
q: {topic: /joint_states, field: position}
theta: {topic: /joint_states, field: position, prefix: motor/, side: motor}
tau_m: {topic: /motor_torque, side: motor, stamp: log}
accelerometers:
  acc_link1: {topic: /imu, frame_id: acc_link1, unit: g}
  acc_link2: {topic: /imu, frame_id: acc_link2, unit: g}
  acc_link3: {topic: /imu, frame_id: acc_link3, unit: g}
"""
GEAR = {"base_yaw": 100.0, "shoulder": 120.0, "elbow": 80.0}  # configs/arm3.yaml
BASE_NS = 1_765_000_000_123_456_789


def write_bag(out: Path, seconds: float) -> int:
    """The recording, written message by message (never held in memory); its message count."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.LATEST)
    T = ts.types
    JS, Imu, F64A = (T[f"{p}/msg/{n}"] for p, n in
                     (("sensor_msgs", "JointState"), ("sensor_msgs", "Imu"),
                      ("std_msgs", "Float64MultiArray")))  # fmt: skip
    Time, Header, V3 = (
        T["builtin_interfaces/msg/Time"],
        T["std_msgs/msg/Header"],
        T["geometry_msgs/msg/Vector3"],
    )
    Q, Layout = T["geometry_msgs/msg/Quaternion"], T["std_msgs/msg/MultiArrayLayout"]
    joints = list(GEAR)[::-1]
    names = [n for j in joints for n in (j, "motor/" + j)] + ["gripper"]
    z9, n_msgs = np.zeros(9), 0
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cj = w.add_connection("/joint_states", JS.__msgtype__, typestore=ts)
        ct = w.add_connection("/motor_torque", F64A.__msgtype__, typestore=ts)
        ci = w.add_connection("/imu", Imu.__msgtype__, typestore=ts)
        for k in range(round(seconds / 0.002)):
            ns, t = BASE_NS + k * 2_000_000, k * 0.002
            stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
            q = {j: 0.3 * np.sin(0.5 * t + i) for i, j in enumerate(GEAR)}
            pos = [v for j in joints for v in (q[j], (q[j] + 1e-3) * GEAR[j])] + [0.0]
            js = JS(header=Header(stamp=stamp, frame_id=""), name=names, position=np.array(pos),
                    velocity=np.zeros(0), effort=np.zeros(0))  # fmt: skip
            w.write(cj, ns + 1000, ts.serialize_cdr(js, JS.__msgtype__))
            tau = F64A(layout=Layout(dim=[], data_offset=0), data=np.array([0.1, 0.2, 0.3]))
            w.write(ct, ns + 300_000, ts.serialize_cdr(tau, F64A.__msgtype__))
            for s in ("acc_link1", "acc_link2", "acc_link3"):
                imu = Imu(header=Header(stamp=stamp, frame_id=s),
                          orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=z9,
                          angular_velocity=V3(x=0.0, y=0.0, z=0.0), angular_velocity_covariance=z9,
                          linear_acceleration=V3(x=0.0, y=0.0, z=1.0 + 0.01 * np.sin(t)),
                          linear_acceleration_covariance=z9)  # fmt: skip
                w.write(ci, ns + 2000, ts.serialize_cdr(imu, Imu.__msgtype__))
            n_msgs += 5
    return n_msgs


ANCHOR = """
import resource, sys
import sea_multilink.ros_import, sea_multilink.robot, sea_multilink.log  # the same imports
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
with AnyReader([__import__('pathlib').Path(sys.argv[1])],
               default_typestore=get_typestore(Stores.LATEST)) as r:
    for conn, _t, data in r.messages():
        r.deserialize(data, conn.msgtype)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""
IMPORT = """
import resource, sys
from sea_multilink.cli import main
assert main(["import", sys.argv[1], "--config", "arm3", "--map", sys.argv[2], "--out",
             sys.argv[3], "--quiet"]) == 0
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def peak_mb(script: str, *args: str) -> float:
    env_path = {"PYTHONPATH": str(ROOT)}
    import os

    out = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True,
                         check=True, env={**os.environ, **env_path})  # fmt: skip
    return int(out.stdout.strip().splitlines()[-1]) / 1024  # ru_maxrss is in KiB on Linux


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, nargs=2, default=[60.0, 300.0])
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        mapping = Path(d) / "map.yaml"
        mapping.write_text(MAP)
        for seconds in args.seconds:
            bag = Path(d) / f"bag{seconds:g}"
            n = write_bag(bag, seconds)
            a = peak_mb(ANCHOR, str(bag))
            i = peak_mb(IMPORT, str(bag), str(mapping), str(Path(d) / f"log{seconds:g}.csv"))
            rows.append((seconds, n, a, i))
    print(
        f"{'recording [s]':>13} {'messages':>9} {'anchor peak [MB]':>17} {'import peak [MB]':>17}"
    )
    for s, n, a, i in rows:
        print(f"{s:>13g} {n:>9} {a:>17.0f} {i:>17.0f}")
    (s0, _, a0, i0), (s1, _, a1, i1) = rows
    slope_a, slope_i = (a1 - a0) / (s1 - s0), (i1 - i0) / (s1 - s0)  # [MB per s of recording]
    print(
        f"growth per hour of recording [GB]: anchor {slope_a * 3600 / 1024:.2f}, import "
        f"{slope_i * 3600 / 1024:.2f}; import of 1 h projected: "
        f"{(i0 + slope_i * (3600 - s0)) / 1024:.2f} GB"
    )


if __name__ == "__main__":
    main()
