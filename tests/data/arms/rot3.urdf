<?xml version="1.0"?>
<!-- rot3: a 3-joint test arm that is not bundled, written as CAD exports write them: every
     joint origin carries a rotation. base_yaw: origin yawed 0.3 rad, axis z (vertical);
     shoulder: origin rpy = (pi/2, 0, 0) with axis z, i.e. horizontal (world -y at q = 0);
     elbow: origin rpy = (0.2, -0.3, 0.1), axis tilted (0.3, 0.2, 0.933). Inertias of solid
     boxes and cylinders about their COM, the inertial frames rotated too. -->
<robot name="rot3">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="5.0"/>
      <inertia ixx="0.0122" ixy="0" ixz="0" iyy="0.0122" iyz="0" izz="0.016"/>
    </inertial>
  </link>
  <joint name="base_yaw" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="30" velocity="3"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.02 0 0.1" rpy="0 0 0.4"/>
      <mass value="2.5"/>
      <inertia ixx="0.009895833" ixy="0" ixz="0" iyy="0.009895833" iyz="0" izz="0.003125"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" effort="60" velocity="3"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0.01 0" rpy="0.1 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.00245" ixy="0" ixz="0" iyy="0.041225" iyz="0" izz="0.041225"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0.2 -0.3 0.1"/>
    <axis xyz="0.29992668 0.19995112 0.93277197"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="4"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.175 0 0.01" rpy="0 0.2 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.000625" ixy="0" ixz="0" iyy="0.015625" iyz="0" izz="0.015625"/>
    </inertial>
  </link>
</robot>
