kind: sea_multilink.accelerometer
sensor: acc
joint: joint
link: link
date: '2026-12-16T03:30:35+00:00'
source: simulated calibration run
mode: dh
parameters:
  theta_S:
    value: 0.050057785349157224
    std_error: 5.852240154650488e-05
    observable: true
  d_S:
    value: 0.02
    std_error: .nan
    observable: false
  r_S:
    value: 0.29994362762807514
    std_error: 6.605331848800019e-05
    observable: true
  alpha_S:
    value: 0.09997123541515077
    std_error: 7.194946522999104e-05
    observable: true
  b_x:
    value: 0.0502520001740048
    std_error: 0.0003016920310004223
    observable: true
  b_y:
    value: -0.0807381711625047
    std_error: 0.0005622361432828856
    observable: true
  b_z:
    value: 0.030053600881468943
    std_error: 0.00030276487124130877
    observable: true
mount:
  xyz:
  - 0.29956790944088224
  - 0.015008243998175947
  - 0.02
  rpy:
  - 0.09997123541515075
  - -0.0
  - 0.050057785349157224
  frame: link
bias:
- 0.0502520001740048
- -0.0807381711625047
- 0.030053600881468943
bias_observable:
- true
- true
- true
unobservable:
- +1.00·d_S
hint: the sensor's position along the joint axis (d_S in the DH form) does not change its reading while
  the axis stays fixed in space; it becomes observable only if the joint axis itself rotates during the
  run (move an upstream joint at the same time); on a single-joint rig measure it mechanically; the prior
  (config) values are kept in the unobservable directions
samples:
  used: 5500
  saturated: 0
  missing: 0
rms_residual:
- 0.004045826768485804
- 0.004403951362971144
- 0.0035768491802503277
cond: 36.39026786839049
