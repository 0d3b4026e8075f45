<?xml version="1.0"?>
<robot name="bent_three_link">
  <link name="base_link"/>
  <joint name="mount" type="fixed"><parent link="base_link"/><child link="pedestal"/>
    <origin xyz="0.1 -0.05 0.2" rpy="0.1 -0.2 0.3"/></joint>
  <link name="pedestal">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="5"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="0.1"/></geometry></collision>
  </link>
  <joint name="yaw" type="revolute"><parent link="pedestal"/><child link="link1"/>
    <origin xyz="0 0 0.15" rpy="0 0 0.4"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="60" velocity="1.5"/></joint>
  <link name="link1">
    <inertial><origin xyz="0.05 0 0.1" rpy="0 0 0"/><mass value="3.2"/>
      <inertia ixx="0.031" ixy="0.002" ixz="-0.001" iyy="0.027" iyz="0.0015" izz="0.012"/></inertial>
    <collision><origin xyz="0 0 0.15" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
  </link>
  <joint name="pitch" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0.08 0.3" rpy="1.2 0.3 -0.5"/><axis xyz="0.3 0.8 -0.52"/>
    <limit lower="-2" upper="2" effort="45" velocity="1.5"/></joint>
  <link name="link2">
    <inertial><origin xyz="0.2 0.01 -0.02" rpy="0.1 0.2 0.3"/><mass value="2.1"/>
      <inertia ixx="0.004" ixy="0.0004" ixz="0.0002" iyy="0.031" iyz="-0.0003" izz="0.033"/></inertial>
    <collision><origin xyz="0.2 0 0" rpy="0 0 0"/><geometry><box size="0.4 0.06 0.08"/></geometry></collision>
  </link>
  <joint name="roll" type="continuous"><parent link="link2"/><child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 -0.7 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="20" velocity="3"/></joint>
  <link name="link3">
    <inertial><origin xyz="0.12 0 0.01" rpy="0 0 0"/><mass value="1.3"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.009" iyz="0" izz="0.0092"/></inertial>
    <collision><origin xyz="0.125 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.035" length="0.25"/></geometry></collision>
    <collision><origin xyz="0.26 0 0" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <joint name="wrist_to_tool" type="fixed"><parent link="link3"/><child link="tool"/>
    <origin xyz="0.3 0.02 0" rpy="0.5 0 0.2"/></joint>
  <link name="tool">
    <inertial><origin xyz="0.03 0 0" rpy="0 0 0"/><mass value="0.4"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0004"/></inertial>
    <collision><origin xyz="0.03 0 0" rpy="0 0 0"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
</robot>
