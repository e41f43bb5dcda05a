kind: sea_multilink.dynamics
robot: paper_rig
date: '2026-12-16T03:30:15+00:00'
sources:
  cutoff_hz: '10.0'
  log: simulated excitation
  validate: simulated validation run
  stiffness: simulated static run
joints:
  joint:
    K:
      value: 279.71295702773995
      std_error: 0.10385431243551178
      observable: true
    J_link:
      value: 0.38637903034704174
      std_error: 0.0001370197909591147
      observable: true
    mgl_x:
      value: 9.776835459922971
      std_error: 0.00039886234102616823
      observable: true
    mgl_y:
      value: -0.03422256991941215
      std_error: 0.00031791733406124636
      observable: true
    C_link:
      value: 0.01642527423703087
      std_error: 0.00041692015340996554
      observable: true
    J_m:
      value: 0.3534677775702543
      std_error: 0.004580280222513547
      observable: true
    f_v:
      value: 3.850467328863127
      std_error: 0.023899278127334275
      observable: true
    f_c:
      value: 3.6017008130775436
      std_error: 0.012487903204419554
      observable: true
    diagnostics:
      stiffness:
        n_samples: 8
        rms_residual: 0.00502485017777081
        hysteresis: 3.643854263055312
      link:
        cond: 2.0164469371163354
        rms_residual: 0.00305166504902786
      motor:
        cond: 3.6739112276920993
        rms_residual: 0.09028643654680318
        n_samples: 5040
        n_excluded_slow: 760
        min_speed: 0.05
        active_bounds: []
link_parameters:
- 3.990540264952969
- 0.9966192992987993
- 0.003488527011583998
- -2.7762270259747574e-18
- 0.0020030278898975906
- -0.0008690112131181802
- 0.38669697228899846
- -7.932241803342272e-20
- -1.0438875240270009e-19
- 0.3863790338192352
- 0.016424552390312368
base_parameters:
  names:
  - J_link
  - mgl_x
  - mgl_y
  - C_link
  value:
  - 0.38637903034704174
  - 9.776835459922971
  - -0.03422256991941215
  - 0.01642527423703087
  std_error:
  - 0.0001370197909591147
  - 0.00039886234102616823
  - 0.00031791733406124636
  - 0.00041692015340996554
  cond: 2.0164469371163354
validation:
  joint:
    link:
      rms_error: 0.0025646599446112655
      max_error: 0.009026246769444857
      rms_torque: 5.668878905420568
      relative_rms: 0.0004524104302455542
    motor:
      rms_error: 1.3119204422593012
      max_error: 5.779216123456641
      rms_torque: 6.968478882690774
      relative_rms: 0.18826496633548276
    link_vs_truth:
      rms_error: 0.003468290599385686
      max_error: 0.010936273351332959
      rms_torque: 5.668721696771652
      relative_rms: 0.0006118294008613766
