# The Talos left arm of example-robot-data as `sea-multilink init` configures it, unchanged
# but for this header, the name and the calibration line left out:
#     sea-multilink init talos --urdf example-robot-data:talos_data/robots/talos_left_arm.urdf
# Every SEA value is init's PLACEHOLDER (from the URDF's inertias): an arm we did not design.
# Not a bundled robot: the force-control tests use it (tests/test_talos_force.py,
# docs/control.md "The Talos left arm").
name: talos_sea
urdf: example-robot-data:talos_data/robots/talos_left_arm.urdf
Ts: 0.002                    # [s] control period
gravity: [0.0, 0.0, -9.81]   # [m/s^2] world frame
joints:
  - name: arm_left_2_joint
    stiffness: 12000          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.68    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 2.7    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 1.1    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.0068     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 56   # [N m] at the link side
    motor_torque_noise: 0.056   # [N m] std  PLACEHOLDER
    torque_sensor:               # reference torque sensor for the contact PLACEHOLDER
      rate: 200.0                # [Hz]
      resolution: 0.014   # [N m]
      range: 56       # [N m]
      latency: 0.002             # [s]
      noise: 0.007        # [N m]
  - name: arm_left_3_joint
    stiffness: 110          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.01    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 0.04    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 0.4    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.0001     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 20   # [N m] at the link side
    motor_torque_noise: 0.02   # [N m] std  PLACEHOLDER
  - name: arm_left_4_joint
    stiffness: 2900          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.16    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 0.64    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 0.44    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.0016     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 22   # [N m] at the link side
    motor_torque_noise: 0.022   # [N m] std  PLACEHOLDER
  - name: arm_left_5_joint
    stiffness: 54          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.01    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 0.04    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 0.086    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.0001     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 4.3   # [N m] at the link side
    motor_torque_noise: 0.0043   # [N m] std  PLACEHOLDER
  - name: arm_left_6_joint
    stiffness: 230          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.013    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 0.052    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 0.13    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.00013     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 6.6   # [N m] at the link side
    motor_torque_noise: 0.0066   # [N m] std  PLACEHOLDER
  - name: arm_left_7_joint
    stiffness: 230          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.013    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 0.052    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 0.13    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.00013     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 6.6   # [N m] at the link side
    motor_torque_noise: 0.0066   # [N m] std  PLACEHOLDER
locked_joints:                # held at these values [rad or m]
  gripper_left_joint: 0
accelerometers:
  - name: acc_arm_left_2_link
    link: arm_left_2_link
    joint: arm_left_2_joint
    mount: {xyz: [0.02607, 0.00049, -0.05209], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_arm_left_3_link
    link: arm_left_3_link
    joint: arm_left_3_joint
    mount: {xyz: [0.0253734, 0.0430835, -0.22291], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_arm_left_4_link
    link: arm_left_4_link
    joint: arm_left_4_joint
    mount: {xyz: [-0.0121617, -0.02107, -0.0484984], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_arm_left_5_link
    link: arm_left_5_link
    joint: arm_left_5_joint
    mount: {xyz: [-0.00092009, 0.0499915, 0.07963], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_arm_left_6_link
    link: arm_left_6_link
    joint: arm_left_6_joint
    mount: {xyz: [2e-05, -0.047898, -0.0143451], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_arm_left_7_link
    link: arm_left_7_link
    joint: arm_left_7_joint
    mount: {xyz: [0.00391258, 0.00488529, -0.105002], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
contacts:                      # the plate the seven-stage experiment presses (joint arm_left_2_joint)
  - name: plate
    link: arm_left_7_link
    point: [0.00391258, 0.00488529, -0.105002]   # [m] in the link frame
    plate:
      position: [0.0273201, 0.237366, -0.587968]
      normal: [-0, -0.998341, -0.0575699]
    stiffness: 29000   # [N/m]  PLACEHOLDER
    damping: 1.2     # [N s/m]
home: [0.05, 0, -0.05, 0, 0, 0]   # [rad] the scenarios' start pose, in the order of joints
sim:
  substeps: 10                  # from the highest elastic mode (docs/config.md)
  seed: 0
