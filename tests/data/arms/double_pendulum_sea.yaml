# The double pendulum of example-robot-data (double_pendulum_continuous.urdf: horizontal
# axes along x, light links, 0.33 kg outer link) as an SEA arm; the SEA values are chosen.
name: double_pendulum_sea
urdf: example-robot-data:double_pendulum_description/urdf/double_pendulum_continuous.urdf
Ts: 0.002
gravity: [0.0, 0.0, -9.81]
joints:
  - name: joint1
    stiffness: 100.0
    motor_inertia: 0.05
    motor_viscous: 0.2
    motor_coulomb: 0.1
    link_viscous: 0.002
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 10.0
    motor_torque_noise: 0.002
  - name: joint2
    stiffness: 30.0
    motor_inertia: 0.02
    motor_viscous: 0.1
    motor_coulomb: 0.05
    link_viscous: 0.002
    gear_ratio: 100.0
    motor_encoder_bits: 14
    link_encoder_bits: 17
    torque_limit: 10.0
    motor_torque_noise: 0.002
home: [3.14159, 0.0]
sim:
  substeps: 8
  seed: 0
