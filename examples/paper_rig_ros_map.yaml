# Import mapping for the bundled paper_rig (docs/import.md): which topic and field of a ROS 2
# recording feeds which log column. Use it as
#   sea-multilink import RECORDING --config paper_rig --map examples/paper_rig_ros_map.yaml --out log.csv
# The recording it describes (tests/ros_recordings.py writes one from a simulated run):
#   /joint_states   sensor_msgs/msg/JointState   names [joint, motor/joint], position [rad]:
#                   the link encoder and the motor's own encoder (before the 100:1 gear)
#   /motor_torque   std_msgs/msg/Float64MultiArray   the motor torque at the motor side [N·m]
#   /imu            sensor_msgs/msg/Imu   frame_id acc, linear_acceleration in g
#   /torque_sensor  geometry_msgs/msg/WrenchStamped   wrench.force.y [N] at 0.5 m from the axis
stamp: header                # sample times from header.stamp unless a source says otherwise
q:                           # link encoder of every joint: JointState position of <joint>
  topic: /joint_states
  field: position
  unit: rad
theta:                       # motor encoder: JointState position of motor/<joint>
  topic: /joint_states
  field: position
  prefix: motor/
  side: motor                # the motor's own angle: divided by the joint's gear_ratio (100)
tau_m:
  topic: /motor_torque       # Float64MultiArray data[i] for the i-th joint (the robot's order)
  side: motor                # torque at the motor: multiplied by the gear ratio
  stamp: log                 # Float64MultiArray has no header: the time it was recorded
accelerometers:
  acc:
    topic: /imu
    frame_id: acc            # only the Imu messages of this sensor
    unit: g                  # linear_acceleration in g: times 9.80665
tau_ext_ref:
  joint:
    topic: /torque_sensor
    field: wrench.force.y    # a force [N] ...
    scale: 0.5               # ... times its lever arm [m]: N·m
