"""Configure a new SEA robot from its URDF: one YAML file next to it, then simulate and log.

    python examples/new_robot.py [OUTPUT_DIR]

Writes a two-link planar arm's URDF and YAML into OUTPUT_DIR (default: a temporary folder),
loads it, prints what sea_multilink understood, simulates a calibration swing with the
configured sensors and writes the log. docs/config.md describes every key.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from sea_multilink import SeaRobot
from sea_multilink.experiments.scenarios import calibration, run_scenario
from sea_multilink.log import read_log, write_log

URDF = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.5" rpy="1.5707963 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="60" velocity="4"/>
  </joint>
  <link name="upper">
    <inertial><origin xyz="0.15 0 0"/><mass value="2.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.016" iyz="0" izz="0.016"/></inertial>
  </link>
  <joint name="elbow" type="continuous">
    <parent link="upper"/><child link="fore"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="fore">
    <inertial><origin xyz="0.12 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/></inertial>
  </link>
</robot>
"""

SEA = """    stiffness: {K}
    motor_inertia: 0.2
    motor_viscous: 0.5
    motor_coulomb: 0.3
    link_viscous: 0.01
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 40.0
"""

ACC = """    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
"""

YAML = f"""name: two_link
urdf: two_link.urdf            # relative to this file
Ts: 0.002
joints:
  - name: shoulder
{SEA.format(K=800.0)}  - name: elbow
{SEA.format(K=400.0)}accelerometers:
  - name: acc_upper
    link: upper
    joint: shoulder
    mount: {{theta_S: 0.0, d_S: 0.02, r_S: 0.25, alpha_S: 0.0}}   # Eq. 10-12
    bias: [0.02, -0.01, 0.03]
{ACC}  - name: acc_fore
    link: fore
    joint: elbow
    mount: {{xyz: [0.2, 0.0, 0.02], rpy: [0.0, 0.0, 0.1]}}
    bias: [-0.01, 0.02, 0.0]
{ACC}"""


def main(out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    (out / "two_link.urdf").write_text(URDF)
    (out / "two_link.yaml").write_text(YAML)
    robot = SeaRobot.from_yaml(out / "two_link.yaml")
    print(robot)
    result = run_scenario(robot, calibration(robot, seconds_per_joint=3.0))
    path = write_log(out / "calibration.csv", result.log, meta=result.meta)
    log = read_log(path, robot)  # checked against the robot, as a real rig's log would be
    print(f"{path}: {log.n_ticks} ticks, accelerometers {list(log.sensor_names)}")
    return path


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp()))
