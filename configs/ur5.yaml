# The 6-DOF Universal Robots UR5 of example-robot-data (ur5_robot.urdf, its <transmission>
# blocks ignored) with a series elastic actuator in each joint. The link side (masses,
# inertias, kinematics, limits) is the URDF's; the SEA side below is chosen (see
# docs/robots.md, "ur5"). SI units.
#
# Highest elastic mode at the home pose q = [0, -1.2, 1.2, -pi/2, -pi/2, 0] (generalised
# eigenvalues of [[K, -K], [-K, K]] against blkdiag(M(q), J_m), omega = sqrt(lambda)):
# omega_max = 222.3 rad/s (35.4 Hz) <= 250 rad/s, the elbow's link swinging against wrist 1's.
# The six elastic modes are 114.3, 120.7, 134.9, 147.6, 179.6 and 222.3 rad/s. With
# Ts = 0.002 s and substeps = 9 the internal step is 0.22 ms: omega_max * Ts / substeps = 0.049.
name: ur5
urdf: example-robot-data:ur_description/urdf/ur5_robot.urdf
Ts: 0.002                    # [s]
gravity: [0.0, 0.0, -9.81]   # [m/s^2] world frame
joints:
  - name: shoulder_pan_joint
    stiffness: 20000.0         # K [N m/rad]
    motor_inertia: 2.0         # J_m reflected to the link side [kg m^2]
    motor_viscous: 2.0         # f_v [N m s/rad]
    motor_coulomb: 1.5         # f_c [N m] = 1 % of the torque limit
    link_viscous: 0.02         # C_link [N m s/rad]
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 20
    torque_limit: 150.0        # [N m] the URDF effort limit
    motor_torque_noise: 0.02   # [N m] std
  - name: shoulder_lift_joint
    stiffness: 20000.0
    motor_inertia: 2.0
    motor_viscous: 2.0
    motor_coulomb: 1.5
    link_viscous: 0.02
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 20
    torque_limit: 150.0
    motor_torque_noise: 0.02
    torque_sensor:           # reference joint-torque sensor on the joint that presses the table
      rate: 1000.0           # [Hz]
      resolution: 0.01       # [N m]
      range: 150.0           # [N m]
      latency: 0.001         # [s]
      noise: 0.02            # [N m]
  - name: elbow_joint
    stiffness: 10000.0
    motor_inertia: 1.0
    motor_viscous: 1.5
    motor_coulomb: 1.0
    link_viscous: 0.02
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 19
    torque_limit: 150.0
    motor_torque_noise: 0.02
  - name: wrist_1_joint
    stiffness: 2000.0
    motor_inertia: 0.3
    motor_viscous: 0.4
    motor_coulomb: 0.3
    link_viscous: 0.005
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 19
    torque_limit: 28.0
    motor_torque_noise: 0.005
  - name: wrist_2_joint
    stiffness: 2000.0
    motor_inertia: 0.3
    motor_viscous: 0.4
    motor_coulomb: 0.3
    link_viscous: 0.005
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 19
    torque_limit: 28.0
    motor_torque_noise: 0.005
  - name: wrist_3_joint
    stiffness: 500.0
    motor_inertia: 0.2
    motor_viscous: 0.3
    motor_coulomb: 0.2
    link_viscous: 0.005
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 28.0
    motor_torque_noise: 0.005
accelerometers:
  - name: acc1               # DH form, joint-axis frame (= link frame: the pan axis is z)
    link: shoulder_link
    joint: shoulder_pan_joint
    mount: {theta_S: 3.1416, d_S: 0.02, r_S: 0.07, alpha_S: 0.0}
    bias: [0.05, -0.03, 0.02]     # [m/s^2]
    noise: 0.02                   # [m/s^2] std per axis
    range: 39.2266                # [m/s^2] = 4 g
    resolution: 0.000196133       # [m/s^2] = 0.02 mg
    rate: 500.0                   # [Hz]
    bandwidth: 250.0              # [Hz]
  - name: acc2               # xyz + rpy in the link frame: on the upper-arm tube
    link: upper_arm_link
    joint: shoulder_lift_joint
    mount: {xyz: [0.05, -0.06, 0.25], rpy: [0.10, 0.0, 0.0]}
    bias: [-0.04, 0.06, -0.01]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc3               # xyz + rpy: on the forearm tube
    link: forearm_link
    joint: elbow_joint
    mount: {xyz: [0.04, 0.0, 0.20], rpy: [0.0, -0.10, 0.20]}
    bias: [0.02, 0.03, -0.05]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc4               # xyz + rpy: on the wrist-1 housing
    link: wrist_1_link
    joint: wrist_1_joint
    mount: {xyz: [0.0, 0.09, 0.045], rpy: [1.5708, 0.0, 0.0]}
    bias: [-0.06, -0.02, 0.04]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc5               # DH form (the wrist-2 axis is the link's z)
    link: wrist_2_link
    joint: wrist_2_joint
    mount: {theta_S: 1.0, d_S: 0.08, r_S: 0.045, alpha_S: 0.10}
    bias: [0.03, -0.05, -0.03]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc6               # xyz + rpy: on the flange ring, 4 cm off the wrist-3 axis (y)
    link: wrist_3_link
    joint: wrist_3_joint
    mount: {xyz: [0.04, 0.07, 0.0], rpy: [0.0, 0.0, 0.20]}
    bias: [-0.02, 0.04, 0.06]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
contacts:
  - name: table
    link: tool0
    point: [0.0, 0.0, 0.0]          # [m] the flange's centre
    plate:                          # horizontal table 3 cm below the flange at home
      position: [0.641, 0.109, 0.373]  # (flange at x = 0.641, y = 0.109, z = 0.403 m there)
      normal: [0.0, 0.0, 1.0]
    stiffness: 5000.0               # [N/m]
    damping: 5.0                    # [N s/m]
home: [0.0, -1.2, 1.2, -1.5708, -1.5708, 0.0]   # [rad] the upper arm leaning forward, the tool pointing down
estimation:
  jerk_psd: 2.0e4            # [rad^2/s^7] as the Panda's (slow arm motions)
identification:
  excitation:                # faster than the default (as the Panda's): the base joint and the
    f0: 0.2                  # wrist roll carry torques well above the encoders' floor
    v_max: 2.6               # [rad/s]
    a_max: 25.0              # [rad/s^2]
sim:
  substeps: 9                # internal rate 4.5 kHz (see the header)
  seed: 0
