<?xml version="1.0"?>
<!-- The single-joint SEA rig of Wang et al. (2023), section 5 and Table 4.
     The paper gives no link mass or length. This geometry reproduces Table 4 exactly with
     |g| = 9.81 m/s^2 (see docs/robots.md for the derivation):
       m = mgl_x / (|g| l_x) with l_x = 0.25 m             -> m = 3.99054026503568 kg
       l_y = -mgl_y / (m |g|)                              -> 0.000871071238811 m
       I_zz,com = J_link - m (l_x^2 + l_y^2)               -> 0.137288205552575 kg m^2
     The joint frame's z axis is the (horizontal) joint axis and its x axis points down, so
     q = 0 hangs down and g(q) = mgl_x sin q - mgl_y cos q (Eq. 4). -->
<robot name="paper_rig">
  <link name="base">
    <visual>
      <origin xyz="0 -0.05 0.4"/>
      <geometry><box size="0.12 0.06 0.8"/></geometry>
    </visual>
  </link>
  <joint name="joint" type="revolute">
    <parent link="base"/>
    <child link="link"/>
    <origin xyz="0 0 0.8" rpy="-1.5707963267948966 1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="40" velocity="10"/>
  </joint>
  <link name="link">
    <inertial>
      <origin xyz="0.25 0.000871071238811 0"/>
      <mass value="3.99054026503568"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.137288205552575" iyz="0" izz="0.137288205552575"/>
    </inertial>
    <visual>
      <origin xyz="0.3 0 0"/>
      <geometry><box size="0.6 0.04 0.04"/></geometry>
    </visual>
  </link>
</robot>
