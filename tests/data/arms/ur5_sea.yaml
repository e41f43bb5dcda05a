# The UR5 of example-robot-data (ur5_robot.urdf, its <transmission> blocks ignored) as an
# SEA arm: the link side is the URDF's, the SEA values are chosen (docs/identification.md,
# "Real arms"). Not a bundled robot: the identification tests and benchmark use it.
name: ur5_sea
urdf: example-robot-data:ur_description/urdf/ur5_robot.urdf
Ts: 0.002
gravity: [0.0, 0.0, -9.81]
joints:
  - name: shoulder_pan_joint
    stiffness: 20000.0
    motor_inertia: 2.0
    motor_viscous: 2.0
    motor_coulomb: 1.5
    link_viscous: 0.02
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 150.0
    motor_torque_noise: 0.02
  - name: shoulder_lift_joint
    stiffness: 20000.0
    motor_inertia: 2.0
    motor_viscous: 2.0
    motor_coulomb: 1.5
    link_viscous: 0.02
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 150.0
    motor_torque_noise: 0.02
  - name: elbow_joint
    stiffness: 10000.0
    motor_inertia: 1.0
    motor_viscous: 1.5
    motor_coulomb: 1.0
    link_viscous: 0.02
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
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
    link_encoder_bits: 17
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
    link_encoder_bits: 17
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
identification:
  excitation:                # faster than the default (as the Panda's): the base joint and the
    f0: 0.2                  # wrist roll carry torques well above the encoders' floor
    v_max: 2.6               # [rad/s]
    a_max: 25.0              # [rad/s^2]
home: [0.0, -1.2, 1.2, -1.5, -1.57, 0.0]
sim:
  substeps: 8
  seed: 0
