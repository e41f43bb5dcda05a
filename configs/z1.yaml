# The 6-DOF Unitree Z1 of example-robot-data (z1.urdf, its <transmission> blocks ignored)
# with a series elastic actuator in each of joint1..6 and the gripper locked closed. The link
# side (masses, inertias, kinematics, limits) is the URDF's; the SEA side below is chosen
# (see docs/robots.md, "z1"). SI units.
#
# Highest elastic mode at the home pose q = [0, 2.0, -1.5, 1.0708, 0, 0] (the gripper pointing
# down; generalised eigenvalues of [[K, -K], [-K, K]] against blkdiag(M(q), J_m),
# omega = sqrt(lambda)): omega_max = 259.4 rad/s (41.3 Hz), the wrist roll joint6 (M_66 =
# 0.0008 kg m^2 with the gripper; K_6 = 50 puts its locked-motor mode at 256 rad/s). The six
# elastic modes are 86.8, 87.0, 101.4, 148.5, 237.9 and 259.4 rad/s. With Ts = 0.002 s and
# substeps = 12 the internal step is 0.17 ms: omega_max * Ts / substeps = 0.043.
name: z1
urdf: example-robot-data:z1_description/urdf/z1.urdf
Ts: 0.002                    # [s]
gravity: [0.0, 0.0, -9.81]   # [m/s^2] world frame
locked_joints: {jointGripper: 0.0}   # [rad] gripper closed
joints:
  - name: joint1
    stiffness: 1500.0          # K [N m/rad]
    motor_inertia: 0.3         # J_m reflected to the link side [kg m^2]
    motor_viscous: 0.5         # f_v [N m s/rad]
    motor_coulomb: 0.4         # f_c [N m]
    link_viscous: 0.01         # C_link [N m s/rad]
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 19
    torque_limit: 30.0         # [N m] the URDF effort limit
    motor_torque_noise: 0.01   # [N m] std
  - name: joint2
    stiffness: 2500.0
    motor_inertia: 0.4
    motor_viscous: 0.6
    motor_coulomb: 0.5
    link_viscous: 0.01
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 18
    torque_limit: 60.0
    motor_torque_noise: 0.01
    torque_sensor:           # reference joint-torque sensor on the joint that presses the table
      rate: 1000.0           # [Hz]
      resolution: 0.005      # [N m]
      range: 60.0            # [N m]
      latency: 0.001         # [s]
      noise: 0.01            # [N m]
  - name: joint3
    stiffness: 1500.0
    motor_inertia: 0.3
    motor_viscous: 0.5
    motor_coulomb: 0.4
    link_viscous: 0.01
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 19
    torque_limit: 30.0
    motor_torque_noise: 0.01
  - name: joint4
    stiffness: 300.0
    motor_inertia: 0.1
    motor_viscous: 0.2
    motor_coulomb: 0.15
    link_viscous: 0.005
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 30.0
    motor_torque_noise: 0.005
  - name: joint5
    stiffness: 200.0
    motor_inertia: 0.1
    motor_viscous: 0.2
    motor_coulomb: 0.15
    link_viscous: 0.005
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 30.0
    motor_torque_noise: 0.005
  - name: joint6
    stiffness: 50.0
    motor_inertia: 0.05
    motor_viscous: 0.1
    motor_coulomb: 0.1
    link_viscous: 0.005
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 5.0          # [N m] the spring's range (0.1 rad), not the URDF's 30
    motor_torque_noise: 0.005
accelerometers:
  - name: acc1               # DH form, joint-axis frame (= link frame: joint1's axis is z)
    link: link01
    joint: joint1
    mount: {theta_S: 3.1416, d_S: 0.03, r_S: 0.045, alpha_S: 0.0}
    bias: [0.05, -0.03, 0.02]     # [m/s^2]
    noise: 0.02                   # [m/s^2] std per axis
    range: 39.2266                # [m/s^2] = 4 g
    resolution: 0.000196133       # [m/s^2] = 0.02 mg
    rate: 500.0                   # [Hz]
    bandwidth: 250.0              # [Hz]
  - name: acc2               # xyz + rpy in the link frame: on the upper arm
    link: link02
    joint: joint2
    mount: {xyz: [-0.20, 0.0, 0.03], rpy: [0.10, 0.0, 0.0]}
    bias: [-0.04, 0.06, -0.01]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc3               # xyz + rpy: on the forearm
    link: link03
    joint: joint3
    mount: {xyz: [0.15, 0.0, 0.045], rpy: [0.0, 0.10, 0.20]}
    bias: [0.02, 0.03, -0.05]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc4               # xyz + rpy: on the wrist-pitch housing
    link: link04
    joint: joint4
    mount: {xyz: [0.05, 0.0, 0.03], rpy: [1.5708, 0.0, 0.0]}
    bias: [-0.06, -0.02, 0.04]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc5               # DH form (joint5's axis is the link's z)
    link: link05
    joint: joint5
    mount: {theta_S: 0.0, d_S: 0.01, r_S: 0.04, alpha_S: 0.10}
    bias: [0.03, -0.05, -0.03]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
  - name: acc6               # xyz + rpy: on the gripper's base, 3 cm off joint6's axis (x)
    link: link06
    joint: joint6
    mount: {xyz: [0.03, 0.03, 0.0], rpy: [0.0, 0.0, 0.20]}
    bias: [-0.02, 0.04, 0.06]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
contacts:
  - name: table
    link: gripperStator
    point: [0.149, 0.0, 0.0]        # [m] the tip of the fixed jaw (the collision mesh's end)
    plate:                          # horizontal table 2 cm below the jaw tip at home
      position: [0.364, 0.0, 0.028]   # (tip at x = 0.364, z = 0.048 m there)
      normal: [0.0, 0.0, 1.0]
    stiffness: 5000.0               # [N/m]
    damping: 5.0                    # [N s/m]
home: [0.0, 2.0, -1.5, 1.0708, 0.0, 0.0]   # [rad] the arm reaching forward, the gripper pointing down
estimation:
  jerk_psd: 2.0e4            # [rad^2/s^7] as the Panda's (slow arm motions)
identification:
  excitation:                # faster than the default (as the Panda's): the base joint and the
    f0: 0.2                  # wrist roll carry torques well above the encoders' floor
    v_max: 2.6               # [rad/s]
    a_max: 25.0              # [rad/s^2]
sim:
  substeps: 12               # see the header
  seed: 0
