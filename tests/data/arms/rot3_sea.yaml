# rot3 (tests/data/arms/rot3.urdf): rotated joint origins, not a bundled robot; the SEA values
# are arm3's (sea_multilink/robots/arm3/arm3.yaml). Used by tests/test_identification_arms.py.
name: rot3
urdf: rot3.urdf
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
sim:
  substeps: 10                      # internal rate 5 kHz (see the header)
  seed: 0
