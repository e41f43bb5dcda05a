# tilt3: a 3-joint spatial SEA arm whose URDF carries a rotation (rpy) in every joint origin, a
# tilted elbow axis (0, 0.6, 0.8) and no joint axis along its link frame's z, as CAD exports do;
# the yaw column's accelerometer sits 1.5 cm from the base axis (inside the column's housing),
# the hard case for estimation. Every value is SI; docs/config.md explains each key and
# docs/robots.md the choices below.
#
# Highest elastic mode at q = 0 (generalised eigenvalues of [[K, -K], [-K, K]] against
# blkdiag(M(0), J_m), omega = sqrt(lambda)): omega_max = 224.1 rad/s (35.7 Hz); the other
# elastic modes are 83.7 and 87.1 rad/s (the remaining three eigenvalues are the rigid modes,
# 0). With Ts = 0.002 s and substeps = 10 the internal step is 0.2 ms and
# omega_max * Ts / substeps = 0.045 <= 0.05 (substeps = 9 would give 0.0498, at the limit).
name: tilt3
urdf: ../urdf/tilt3.urdf
Ts: 0.002                    # [s]
gravity: [0.0, 0.0, -9.81]   # [m/s^2] world frame
joints:
  - name: base_yaw
    stiffness: 1200.0        # K [N m/rad]
    motor_inertia: 0.30      # J_m reflected to the link side [kg m^2]
    motor_viscous: 0.9       # f_v [N m s/rad]
    motor_coulomb: 0.8       # f_c [N m]
    link_viscous: 0.01       # C_link [N m s/rad]
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 30.0       # [N m] at the link side
    motor_torque_noise: 0.01 # [N m]
  - name: shoulder
    stiffness: 1600.0
    motor_inertia: 0.40
    motor_viscous: 1.1
    motor_coulomb: 0.9
    link_viscous: 0.015
    gear_ratio: 120.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 60.0       # gravity load at q = 0 is 10.4 N m
    motor_torque_noise: 0.02
  - name: elbow
    stiffness: 500.0
    motor_inertia: 0.07
    motor_viscous: 0.35
    motor_coulomb: 0.3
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
  - name: acc_link1          # inside the yaw column's housing, 1.5 cm from the base axis; DH form
    link: link1              # relative to the joint-axis frame (link1 turned so that z is the
    joint: base_yaw          # URDF axis +y)
    mount: {theta_S: 0.60, d_S: 0.14, r_S: 0.015, alpha_S: 0.30}   # [rad, m, m, rad]
    bias: [0.05, 0.03, -0.08]       # [m/s^2]
    noise: 0.02                     # [m/s^2] std per axis
    range: 39.2266                  # [m/s^2] = 4 g
    resolution: 0.000196133         # [m/s^2] = 0.02 mg
    rate: 500.0                     # [Hz]
    bandwidth: 250.0                # [Hz]
  - name: acc_link2          # on the upper arm's top face (y = 0.035 m); xyz + rpy in the link2 frame
    link: link2
    joint: shoulder
    mount: {xyz: [0.21, 0.036, -0.012], rpy: [0.12, -0.07, 0.25]}   # [m], [rad]
    bias: [-0.04, -0.06, 0.05]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
    latency: 0.001
  - name: acc_link3          # on the forearm; DH form relative to the tilted elbow-axis frame;
    link: link3              # a MEMS part with a second-order Butterworth output filter
    joint: elbow
    mount: {theta_S: -0.08, d_S: 0.03, r_S: 0.26, alpha_S: 0.12}
    bias: [0.07, -0.02, 0.03]
    noise: 0.02
    range: 39.2266
    resolution: 0.000196133
    rate: 500.0
    bandwidth: 250.0
    filter_order: 2
contacts:
  - name: plate
    link: link3
    point: [0.30, 0.0, 0.0]         # [m] the forearm tip, r = 0.30 m from the elbow axis
    plate:                          # radial plane through the elbow axis, touched at
      position: [0.38035626, 0.4082212, 0.6162071]    # q = (0, 0, 0.4); normal faces -q_elbow
      normal: [0.7039581, 0.22347177, -0.67416865]
    stiffness: 5000.0               # [N/m]: K_env = k r^2 = 5000 * 0.30^2 = 450 N m/rad
    damping: 2.0                    # [N s/m]
sim:
  substeps: 10                      # internal rate 5 kHz (see the header)
  seed: 0
estimation:
  # the arm filter (the default) with arm3's jerk-rate noise instead of the default 2e5: on the
  # seven-stage run the shoulder's DE max 0.604 -> 0.350 N·m, its stage-6 false torque
  # 0.452 -> 0.256 N·m and its mean NIS 11.5 -> 5.9 (docs/estimation.md, both tables)
  jerk_psd: 1.0e6            # [rad^2/s^7]
