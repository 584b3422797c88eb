<?xml version="1.0"?>
<!--
  The seed paper's mobile manipulator ("A learning paradigm for motion control of mobile
  manipulators"): a differential-drive platform carrying a 3-DOF arm.

  base_link is the wheel-axle midpoint (Pinocchio adds the planar root joint; the
  no-slip constraint is the plant's job).  The arm mount B sits d = 0.3 m ahead of the
  axle at z_B = 0.  theta1 turns about the vertical; theta2 and theta3 turn about +y so
  that eq. (1) of the paper holds exactly:
      x_E = x_B + cos(theta1 + phi) (l2 cos theta2 + l3 cos(theta2 + theta3))
      z_E = l1 - l2 sin theta2 - l3 sin(theta2 + theta3)
  with l1 = 0.6 m, l2 = l3 = 0.5 m (ERRATA.md).
-->
<robot name="paper_mm">
  <link name="base_link">
    <inertial>
      <origin xyz="0.15 0 0.1"/>
      <mass value="20.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
  </link>
  <link name="mount_link"/>
  <joint name="mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="mount_link"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>

  <link name="turret_link">
    <inertial>
      <origin xyz="0 0 0.3"/>
      <mass value="2.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="theta1" type="revolute">
    <parent link="mount_link"/>
    <child link="turret_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" velocity="2.0" effort="50"/>
  </joint>

  <link name="upper_arm_link">
    <inertial>
      <origin xyz="0.25 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <joint name="theta2" type="revolute">
    <parent link="turret_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5708" upper="2.3562" velocity="2.0" effort="50"/>
  </joint>

  <link name="forearm_link">
    <inertial>
      <origin xyz="0.25 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <joint name="theta3" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6180" upper="2.6180" velocity="2.0" effort="50"/>
  </joint>

  <link name="ee_link"/>
  <joint name="ee_joint" type="fixed">
    <parent link="forearm_link"/>
    <child link="ee_link"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
</robot>
