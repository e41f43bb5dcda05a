<?xml version="1.0"?>
<!-- tilt3: a 3-joint spatial SEA arm whose URDF looks like a CAD export: every joint origin
     carries a rotation (rpy), no joint axis is the link frame's z, the elbow's is not a
     coordinate axis at all (see docs/robots.md).
     base_yaw: origin rpy (pi/2, 0, 0.5), axis +y: link1's y axis is world z (a vertical yaw
       axis written as the frame's y; the column's zero is turned 0.5 rad about it).
     shoulder: at the column's top, 0.2 m up link1's y; origin rpy = that of
       Ry(0.35) Rz(0.3) (a turn of 0.35 rad about the vertical link1 y, then 0.3 rad about the
       shoulder axis), axis +z: the shoulder axis is horizontal and at q = 0 the upper arm
       points 0.3 rad (17.2 deg) above the horizontal.
     elbow: at the end of the upper arm (0.36 m along link2's x), origin rpy (0.3, -0.2, 0.1),
       axis (0, 0.6, 0.8) in link3's frame: 22.7 deg from the shoulder axis, loaded by
       Pinocchio as a JointModelRevoluteUnaligned.
     Links are uniform solids, inertias about their COM:
       link1 cylinder  m = 2.5 kg, r = 0.05 m, h = 0.20 m (along link1's y):
             Ixx = Izz = m (3 r^2 + h^2) / 12 = 0.009895833, Iyy = m r^2 / 2 = 0.003125
       link2 box       m = 2.8 kg, 0.36 x 0.07 x 0.07 m:
             Ixx = m (b^2 + c^2) / 12 = 0.002286667, Iyy = Izz = m (a^2 + c^2) / 12 = 0.031383333
       link3 box       m = 1.2 kg, 0.30 x 0.05 x 0.05 m:
             Ixx = 0.0005, Iyy = Izz = 0.00925
     Every principal triple satisfies the triangle inequality (they come from real solids). -->
<robot name="tilt3">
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
    <origin xyz="0 0 0.1" rpy="1.5707963267948966 0 0.5"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="30" velocity="3"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0.1 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.009895833333333" ixy="0" ixz="0" iyy="0.003125" iyz="0" izz="0.009895833333333"/>
    </inertial>
    <visual>
      <origin xyz="0 0.1 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.2 0" rpy="0.10745776576270857 0.33374405925880057 0.31811695575854104"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" effort="60" velocity="3"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.18 0 0"/>
      <mass value="2.8"/>
      <inertia ixx="0.002286666666667" ixy="0" ixz="0" iyy="0.031383333333333" iyz="0" izz="0.031383333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.18 0 0"/>
      <geometry><box size="0.36 0.07 0.07"/></geometry>
    </visual>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.36 0 0" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="4"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.15 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.00925" iyz="0" izz="0.00925"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0"/>
      <geometry><box size="0.30 0.05 0.05"/></geometry>
    </visual>
  </link>
</robot>
