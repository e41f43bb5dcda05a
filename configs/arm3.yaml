# arm3: a 3-joint spatial SEA arm with non-parallel axes (yaw, shoulder pitch, elbow tilted
# 30 deg from the shoulder axis). Every value is SI; docs/config.md explains each key and
# docs/robots.md the choices below.
#
# Highest elastic mode at q = 0 (generalised eigenvalues of [[K, -K], [-K, K]] against
# blkdiag(M(0), J_m), omega = sqrt(lambda)): omega_max = 204.4 rad/s (32.5 Hz); the other
# elastic modes are 76.2 and 82.3 rad/s (the remaining three eigenvalues are the rigid modes,
# 0). With Ts = 0.002 s and substeps = 10 the internal step is 0.2 ms and
# omega_max * Ts / substeps = 0.041 <= 0.05 (substeps = 8 would give 0.051).
name: arm3
urdf: ../urdf/arm3.urdf
Ts: 0.002                    # [s]
gravity: [0.0, 0.0, -9.81]   # [m/s^2] world frame
joints:
  - name: base_yaw
    stiffness: 1200.0        # K [N m/rad]
    motor_inertia: 0.30      # J_m reflected to the link side [kg m^2]
    motor_viscous: 0.9       # f_v [N m s/rad] (the rig's 3.78 scaled down)
    motor_coulomb: 0.8       # f_c [N m] (the rig's 3.65 scaled down)
    link_viscous: 0.01       # C_link [N m s/rad]
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 30.0       # [N m] at the link side
    motor_torque_noise: 0.01 # [N m]
  - name: shoulder
    stiffness: 1800.0
    motor_inertia: 0.45
    motor_viscous: 1.2
    motor_coulomb: 1.0
    link_viscous: 0.015
    gear_ratio: 120.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 60.0       # peak gravity load at q = 0 is 14.4 N m
    motor_torque_noise: 0.02
  - name: elbow
    stiffness: 600.0
    motor_inertia: 0.08
    motor_viscous: 0.4
    motor_coulomb: 0.35
    link_viscous: 0.005
    gear_ratio: 80.0
    motor_encoder_bits: 15
    link_encoder_bits: 16
    torque_limit: 20.0
    motor_torque_noise: 0.005
    torque_sensor:           # reference sensor for the plate contact
      rate: 200.0            # [Hz]
      resolution: 0.005      # [N m]
      range: 20.0            # [N m]
      latency: 0.002         # [s]
      noise: 0.0025          # [N m]
accelerometers:
  - name: acc_link1          # on the column's surface; DH form relative to the yaw axis frame
    link: link1
    joint: base_yaw
    mount: {theta_S: 0.30, d_S: 0.15, r_S: 0.05, alpha_S: 0.20}   # [rad, m, m, rad]
    bias: [0.04, -0.06, 0.02]       # [m/s^2]
    noise: 0.02                     # [m/s^2] std per axis
    range: 39.2266                  # [m/s^2] = 4 g
    resolution: 0.000196133         # [m/s^2] = 0.02 mg
    rate: 500.0                     # [Hz]
    bandwidth: 250.0                # [Hz]
  - name: acc_link2          # on top of the upper arm; xyz + rpy in the link2 frame
    link: link2
    joint: shoulder
    mount: {xyz: [0.25, 0.0, 0.035], rpy: [0.10, -0.05, 0.20]}    # [m], [rad]
    bias: [-0.03, 0.05, -0.07]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
    latency: 0.001
  - name: acc_link3          # on the forearm; DH form relative to the tilted elbow-axis frame
    link: link3
    joint: elbow
    mount: {theta_S: -0.10, d_S: 0.025, r_S: 0.30, alpha_S: 0.15}
    bias: [0.06, 0.02, -0.04]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
contacts:
  - name: plate
    link: link3
    point: [0.35, 0.0, 0.0]         # [m] the forearm tip, r = 0.35 m from the elbow axis
    plate:                          # radial plane through the elbow axis, touched at
      position: [0.72237135, 0.06814821, 0.18196384]   # q = (0, 0, 0.4); normal faces -q_elbow
      normal: [0.38941834, -0.4605305, 0.79766222]
    stiffness: 4000.0               # [N/m]: K_env = k r^2 = 4000 * 0.35^2 = 490 N m/rad
    damping: 2.0                    # [N s/m]
sim:
  substeps: 10                      # internal rate 5 kHz (see the header)
  seed: 0
estimation:
  # the arm filter (the default) with more jerk-rate noise than the default 2e5: the shoulder's
  # DE max 0.41 -> 0.23 N·m and its stage-6 false torque 0.35 -> 0.21 N·m on the seven-stage
  # run (docs/estimation.md; the bank's tables there give --jerk-psd 2e5 explicitly)
  jerk_psd: 1.0e6            # [rad^2/s^7]
