# The 7-DOF Franka Emika Panda of example-robot-data with a series elastic actuator in each
# of panda_joint1..7 and the fingers locked. The link side (masses, inertias, kinematics,
# limits) is the URDF's; the SEA side below is chosen (see docs/robots.md). SI units.
#
# Highest elastic mode at the "ready" pose q = [0, -0.785, 0, -2.356, 0, 1.571, 0.785]
# (generalised eigenvalues of [[K, -K], [-K, K]] against blkdiag(M(q), J_m),
# omega = sqrt(lambda)): omega_max = 221.1 rad/s (35.2 Hz) <= 250 rad/s; it is mostly joint 7
# (M_77 = 0.0067 kg m^2 with the hand), which is why K_7 is low. The seven elastic modes are
# 97.4, 100.6, 117.7, 156.9, 175.5, 193.5 and 221.1 rad/s. With Ts = 0.002 s and substeps = 4
# the internal step is 0.5 ms: omega_max * Ts / substeps = 0.11.
name: panda
urdf: example-robot-data:panda_description/urdf/panda.urdf
Ts: 0.002                    # [s]
gravity: [0.0, 0.0, -9.81]   # [m/s^2] world frame
locked_joints: {panda_finger_joint1: 0.0, panda_finger_joint2: 0.0}   # [m] fingers closed
joints:
  - name: panda_joint1
    stiffness: 5000.0          # K [N m/rad]
    motor_inertia: 0.6         # J_m reflected to the link side [kg m^2]
    motor_viscous: 1.0         # f_v [N m s/rad]
    motor_coulomb: 0.9         # f_c [N m]
    link_viscous: 0.01         # C_link [N m s/rad]
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 87.0         # [N m] the URDF effort limit
    motor_torque_noise: 0.02
  - name: panda_joint2
    stiffness: 5000.0
    motor_inertia: 0.6
    motor_viscous: 1.0
    motor_coulomb: 0.9
    link_viscous: 0.01
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 87.0
    motor_torque_noise: 0.02
  - name: panda_joint3
    stiffness: 3500.0
    motor_inertia: 0.5
    motor_viscous: 0.8
    motor_coulomb: 0.7
    link_viscous: 0.01
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 87.0
    motor_torque_noise: 0.02
  - name: panda_joint4
    stiffness: 3500.0
    motor_inertia: 0.5
    motor_viscous: 0.8
    motor_coulomb: 0.7
    link_viscous: 0.01
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 87.0
    motor_torque_noise: 0.02
    torque_sensor:           # reference joint-torque sensor on the elbow joint
      rate: 1000.0           # [Hz]
      resolution: 0.01       # [N m]
      range: 100.0           # [N m]
      latency: 0.001         # [s]
      noise: 0.02            # [N m]
  - name: panda_joint5
    stiffness: 1000.0
    motor_inertia: 0.25
    motor_viscous: 0.3
    motor_coulomb: 0.25
    link_viscous: 0.005
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 12.0
    motor_torque_noise: 0.005
  - name: panda_joint6
    stiffness: 800.0
    motor_inertia: 0.25
    motor_viscous: 0.3
    motor_coulomb: 0.25
    link_viscous: 0.005
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 12.0
    motor_torque_noise: 0.005
  - name: panda_joint7
    stiffness: 300.0
    motor_inertia: 0.2
    motor_viscous: 0.2
    motor_coulomb: 0.2
    link_viscous: 0.005
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 12.0
    motor_torque_noise: 0.005
accelerometers:
  - name: acc1               # DH form, joint-axis frame (= link frame here: axes are z)
    link: panda_link1
    joint: panda_joint1
    mount: {theta_S: 1.5708, d_S: -0.10, r_S: 0.07, alpha_S: 0.0}
    bias: [0.05, -0.03, 0.02]     # [m/s^2]
    noise: 0.02                   # [m/s^2] std per axis
    range: 39.2266                # [m/s^2] = 4 g
    resolution: 0.000196133       # [m/s^2] = 0.02 mg
    rate: 500.0                   # [Hz]
    bandwidth: 250.0              # [Hz]
  - name: acc2               # xyz + rpy in the link frame
    link: panda_link2
    joint: panda_joint2
    mount: {xyz: [0.0, -0.10, 0.06], rpy: [0.0, 0.0, 0.10]}
    bias: [-0.04, 0.06, -0.01]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc3               # DH form, joint-axis frame (= link frame here: axes are z)
    link: panda_link3
    joint: panda_joint3
    mount: {theta_S: 0.50, d_S: -0.08, r_S: 0.07, alpha_S: 0.10}
    bias: [0.02, 0.03, -0.05]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc4               # xyz + rpy in the link frame
    link: panda_link4
    joint: panda_joint4
    mount: {xyz: [-0.05, 0.10, 0.07], rpy: [1.5708, 0.0, 0.0]}
    bias: [-0.06, -0.02, 0.04]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc5               # DH form, joint-axis frame (= link frame here: axes are z)
    link: panda_link5
    joint: panda_joint5
    mount: {theta_S: 1.20, d_S: -0.15, r_S: 0.05, alpha_S: -0.20}
    bias: [0.03, -0.05, -0.03]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc6               # xyz + rpy in the link frame
    link: panda_link6
    joint: panda_joint6
    mount: {xyz: [0.08, -0.03, 0.0], rpy: [0.0, 0.20, 0.0]}
    bias: [-0.02, 0.04, 0.06]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc7               # DH form, joint-axis frame (= link frame here: axes are z)
    link: panda_link7
    joint: panda_joint7
    mount: {theta_S: 0.0, d_S: 0.05, r_S: 0.04, alpha_S: 0.0}
    bias: [0.04, 0.01, -0.02]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
contacts:
  - name: table
    link: panda_hand_tcp
    point: [0.0, 0.0, 0.0]          # [m] the TCP (0.107 + 0.1034 m past the flange)
    plate:                          # horizontal table 3.7 cm below the TCP at the ready pose
      position: [0.307, 0.0, 0.45]  # (TCP at x = 0.307 m, z = 0.487 m there)
      normal: [0.0, 0.0, 1.0]
    stiffness: 5000.0               # [N/m]
    damping: 5.0                    # [N s/m]
home: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]   # [rad] the "ready" pose the scenarios start from
estimation:
  # The arm's motions are slower than the rig's and several sensors sit close to their axes:
  # less jerk-rate noise than the default 2e5 halves the proximal joints' q̈ error
  # (docs/estimation.md).
  jerk_psd: 2.0e4            # [rad^2/s^7]
identification:
  excitation:                # faster than the default: joint 7's small inertia needs it for
    f0: 0.2                  # its torques to stand above the encoders' noise (docs/identification.md)
    v_max: 2.6               # [rad/s]
    a_max: 25.0              # [rad/s^2]
sim:
  substeps: 4                       # internal rate 2 kHz (see the header)
  seed: 0
