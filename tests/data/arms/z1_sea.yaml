# The Unitree Z1 of example-robot-data (z1.urdf, its <transmission> blocks ignored) as an
# SEA arm, the gripper locked: the link side is the URDF's, the SEA values are chosen.
name: z1_sea
urdf: example-robot-data:z1_description/urdf/z1.urdf
Ts: 0.002
gravity: [0.0, 0.0, -9.81]
locked_joints: {jointGripper: 0.0}
joints:
  - name: joint1
    stiffness: 1500.0
    motor_inertia: 0.3
    motor_viscous: 0.5
    motor_coulomb: 0.4
    link_viscous: 0.01
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 30.0
    motor_torque_noise: 0.01
  - name: joint2
    stiffness: 2500.0
    motor_inertia: 0.4
    motor_viscous: 0.6
    motor_coulomb: 0.5
    link_viscous: 0.01
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 60.0
    motor_torque_noise: 0.01
  - name: joint3
    stiffness: 1500.0
    motor_inertia: 0.3
    motor_viscous: 0.5
    motor_coulomb: 0.4
    link_viscous: 0.01
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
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
    torque_limit: 30.0
    motor_torque_noise: 0.005
identification:
  excitation:                # faster than the default (as the Panda's): the base joint and the
    f0: 0.2                  # wrist roll carry torques well above the encoders' floor
    v_max: 2.6               # [rad/s]
    a_max: 25.0              # [rad/s^2]
home: [0.0, 1.2, -1.2, 0.0, 0.0, 0.0]
sim:
  substeps: 8
  seed: 0
