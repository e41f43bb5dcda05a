<?xml version="1.0"?>
<!-- rotated3 (test robot): arm3 with a rotation (rpy) in every joint origin and a tilted elbow axis.
     arm3: a 3-joint spatial SEA arm with non-parallel axes (see docs/robots.md).
     base_yaw: vertical axis (z); shoulder: pitch about y; elbow: about an axis tilted 30 deg
     from the shoulder axis towards z, a = (0, cos 30, sin 30), which Pinocchio loads as a
     JointModelRevoluteUnaligned. At q = 0 the upper arm and the forearm point along +x.
     Links are uniform solids, inertias about their COM:
       link1 cylinder  m = 2.5 kg, r = 0.05 m, h = 0.20 m (axis z):
             Ixx = Iyy = m (3 r^2 + h^2) / 12 = 0.009895833, Izz = m r^2 / 2 = 0.003125
       link2 box       m = 3.0 kg, 0.40 x 0.07 x 0.07 m:
             Ixx = m (b^2 + c^2) / 12 = 0.00245, Iyy = Izz = m (a^2 + c^2) / 12 = 0.041225
       link3 box       m = 1.5 kg, 0.35 x 0.05 x 0.05 m:
             Ixx = 0.000625, Iyy = Izz = 0.015625
     Every principal triple satisfies the triangle inequality (they come from real solids). -->
<robot name="rotated3">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="5.0"/>
      <inertia ixx="0.0122" ixy="0" ixz="0" iyy="0.0122" iyz="0" izz="0.016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.08" length="0.1"/></geometry>
    </visual>
  </link>
  <joint name="base_yaw" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="30" velocity="3"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="2.5"/>
      <inertia ixx="0.009895833333333" ixy="0" ixz="0" iyy="0.009895833333333" iyz="0" izz="0.003125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1"/>
      <geometry><cylinder radius="0.05" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2" rpy="1.5707963267948966 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" effort="60" velocity="3"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.00245" ixy="0" ixz="0" iyy="0.041225" iyz="0" izz="0.041225"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0"/>
      <geometry><box size="0.4 0.07 0.07"/></geometry>
    </visual>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="4"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.175 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.000625" ixy="0" ixz="0" iyy="0.015625" iyz="0" izz="0.015625"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0"/>
      <geometry><box size="0.35 0.05 0.05"/></geometry>
    </visual>
  </link>
</robot>
