# The iiwa14 of iiwa_sea.yaml as `sea-multilink init` configures it since its placeholders
# are derived over the workspace (2026-12-16), unchanged but for this header, the name,
# the URDF path and the calibration line left out:
#     sea-multilink init iiwa --urdf iiwa14.urdf
# Not a bundled robot: docs/control.md "Soft environments" uses it.
name: iiwa_workspace_sea
urdf: iiwa14.urdf
Ts: 0.002                    # [s] control period
gravity: [0.0, 0.0, -9.81]   # [m/s^2] world frame
joints:
  - name: iiwa_joint_1
    stiffness: 44000          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 2.5    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 10    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 6.4    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.025     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 320   # [N m] at the link side
    motor_torque_noise: 0.32   # [N m] std  PLACEHOLDER
  - name: iiwa_joint_2
    stiffness: 46000          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 2.6    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 10    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 6.4    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.026     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 320   # [N m] at the link side
    motor_torque_noise: 0.32   # [N m] std  PLACEHOLDER
    torque_sensor:               # reference torque sensor for the contact PLACEHOLDER
      rate: 200.0                # [Hz]
      resolution: 0.08   # [N m]
      range: 320       # [N m]
      latency: 0.002             # [s]
      noise: 0.04        # [N m]
  - name: iiwa_joint_3
    stiffness: 7700          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.43    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 1.7    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 3.6    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.0043     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 180   # [N m] at the link side
    motor_torque_noise: 0.18   # [N m] std  PLACEHOLDER
  - name: iiwa_joint_4
    stiffness: 7700          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.43    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 1.7    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 3.6    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.0043     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 180   # [N m] at the link side
    motor_torque_noise: 0.18   # [N m] std  PLACEHOLDER
  - name: iiwa_joint_5
    stiffness: 210          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.012    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 0.048    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 2.2    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.00012     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 110   # [N m] at the link side
    motor_torque_noise: 0.11   # [N m] std  PLACEHOLDER
  - name: iiwa_joint_6
    stiffness: 150          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.01    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 0.04    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 0.8    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.0001     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 40   # [N m] at the link side
    motor_torque_noise: 0.04   # [N m] std  PLACEHOLDER
  - name: iiwa_joint_7
    stiffness: 50          # K [N m/rad]  PLACEHOLDER: the spring's measured K
    motor_inertia: 0.01    # J_m at the link side [kg m^2]  PLACEHOLDER
    motor_viscous: 0.04    # f_v [N m s/rad]  PLACEHOLDER
    motor_coulomb: 0.8    # f_c [N m]  PLACEHOLDER
    link_viscous: 0.0001     # C_link [N m s/rad]  PLACEHOLDER
    gear_ratio: 100.0            # PLACEHOLDER
    motor_encoder_bits: 14       # counts per motor revolution, before the gear  PLACEHOLDER
    link_encoder_bits: 17        # PLACEHOLDER
    torque_limit: 40   # [N m] at the link side
    motor_torque_noise: 0.04   # [N m] std  PLACEHOLDER
accelerometers:
  - name: acc_iiwa_link_1
    link: iiwa_link_1
    joint: iiwa_joint_1
    mount: {xyz: [0, -0.05, 0.12], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_iiwa_link_2
    link: iiwa_link_2
    joint: iiwa_joint_2
    mount: {xyz: [0.0003, 0.059, 0.042], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_iiwa_link_3
    link: iiwa_link_3
    joint: iiwa_joint_3
    mount: {xyz: [0, 0.05, 0.13], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_iiwa_link_4
    link: iiwa_link_4
    joint: iiwa_joint_4
    mount: {xyz: [0, 0.067, 0.034], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_iiwa_link_5
    link: iiwa_link_5
    joint: iiwa_joint_5
    mount: {xyz: [0.000238093, 0.0499994, 0.076], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_iiwa_link_6
    link: iiwa_link_6
    joint: iiwa_joint_6
    mount: {xyz: [0, 0.05, 0.0004], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
  - name: acc_iiwa_link_7
    link: iiwa_link_7
    joint: iiwa_joint_7
    mount: {xyz: [0.05, 0, 0.02], rpy: [0.0, 0.0, 0.0]}   # in the link frame PLACEHOLDER: where it is mounted
    bias: [0.0, 0.0, 0.0]        # [m/s^2] (calibrate finds it)
    noise: 0.02                  # [m/s^2] std per axis  PLACEHOLDER: datasheet
    range: 39.2266               # [m/s^2] = 4 g
    resolution: 0.000196133      # [m/s^2]
    rate: 500.0                  # [Hz]
    bandwidth: 250.0             # [Hz] the low-pass cutoff
    filter_order: 1              # its Butterworth order (1 or 2): datasheet
contacts:                      # the plate the seven-stage experiment presses (joint iiwa_joint_2)
  - name: plate
    link: iiwa_link_7
    point: [0.05, 0, 0.02]   # [m] in the link frame
    plate:
      position: [0.141697, -2.52351e-16, 1.27141]
      normal: [-0.99853, 1.46358e-16, 0.054209]
    stiffness: 54000   # [N/m]  PLACEHOLDER
    damping: 0.59     # [N s/m]
home: [0, 0, 0, 0, 0, 0, 0]   # [rad] the scenarios' start pose, in the order of joints
sim:
  substeps: 39                  # from the highest elastic mode (docs/config.md)
  seed: 0
