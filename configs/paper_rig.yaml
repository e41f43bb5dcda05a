# The paper's single-DOF SEA rig (Wang et al. 2023, section 5, Tables 2-4).
# Every value is SI; docs/config.md explains each key and docs/robots.md the choices below.
name: paper_rig
urdf: ../urdf/paper_rig.urdf
Ts: 0.002                    # [s] the rig's 2 ms control period
gravity: [0.0, 0.0, -9.81]   # [m/s^2] world frame
joints:
  - name: joint
    stiffness: 280.0         # K [N m/rad] (section 5)
    motor_inertia: 0.3577    # J_m at the link side [kg m^2] (Table 4)
    motor_viscous: 3.7789    # f_v [N m s/rad] (Table 4)
    motor_coulomb: 3.6459    # f_c [N m] (Table 4)
    link_viscous: 0.0161     # C_link [N m s/rad] (Table 4)
    gear_ratio: 100.0        # harmonic drive (not in the paper; chosen)
    motor_encoder_bits: 13   # counts per motor revolution, before the gear
    link_encoder_bits: 16
    torque_limit: 40.0       # [N m] at the link side
    motor_torque_noise: 0.02 # [N m] std of the current-based torque signal (chosen)
    torque_sensor:           # Table 3: 5 kg range, 1/600 kg resolution, 100 Hz, at 0.5 m
      rate: 100.0            # [Hz]
      resolution: 0.008175   # [N m] = 9.81 N/kg / 600 * 0.5 m
      range: 24.525          # [N m] = 5 kg * 9.81 N/kg * 0.5 m
      latency: 0.002         # [s] (chosen: one tick of conversion delay)
      noise: 0.004           # [N m] (chosen, half a resolution step)
accelerometers:
  - name: acc
    link: link
    joint: joint
    mount: {theta_S: 0.05, d_S: 0.02, r_S: 0.30, alpha_S: 0.10}   # Eq. 10-12 [rad, m, m, rad]
    bias: [0.05, -0.08, 0.03]      # [m/s^2]
    noise: 0.02                    # [m/s^2] std per axis (~130 ug/sqrt(Hz) over 250 Hz; chosen)
    range: 39.2266                 # [m/s^2] = 4 g (Table 2)
    resolution: 0.000196133        # [m/s^2] = 0.02 mg (Table 2)
    rate: 500.0                    # [Hz] (Table 2)
    bandwidth: 250.0               # [Hz] (Table 2)
    latency: 0.0                   # [s]
contacts:
  - name: plate
    link: link
    point: [0.5, 0.0, 0.0]         # [m] in the link frame: 0.5 m from the axis
    plate:                         # radial plane touched at q = 0.4 rad; normal faces -q
      position: [-0.19470917115432526, 0.0, 0.3394695029985575]
      normal: [0.9210609940028851, 0.0, -0.3894183423086505]
    stiffness: 1120.0              # [N/m]: K_env = k r^2 = 1120 * 0.5^2 = 280 N m/rad
    damping: 2.0                   # [N s/m]: 0.5 N m s/rad at the joint (chosen)
sim:
  substeps: 10                     # internal rate 5 kHz
  seed: 0
estimation:
  filter: joint                    # the paper's filter (on one joint the arm filter equals it)
# Identified values the main job produced from simulated runs (sea-multilink run paper_rig);
# every command that models the robot reads them (docs/identification.md).
calibration: ../calibration/paper_rig
