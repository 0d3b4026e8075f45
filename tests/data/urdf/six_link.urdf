<?xml version="1.0"?>
<robot name="six_link">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="150" velocity="3.1"/></joint>
  <link name="link1">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="3.7"/>
      <inertia ixx="0.00641333" ixy="0" ixz="0" iyy="0.00641333" iyz="0" izz="0.00666"/></inertial>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.1"/></geometry></collision>
  </link>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0.11 0.1" rpy="0 1.5708 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="3.1" effort="150" velocity="3.1"/></joint>
  <link name="link2">
    <inertial><origin xyz="0 0 0.21" rpy="0 0 0"/><mass value="8.4"/>
      <inertia ixx="0.129832" ixy="0" ixz="0" iyy="0.129832" iyz="0" izz="0.012705"/></inertial>
    <collision><origin xyz="0 0 0.21" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.42"/></geometry></collision>
  </link>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/>
    <origin xyz="0 -0.09 0.42" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3.1" upper="3.1" effort="150" velocity="3.1"/></joint>
  <link name="link3">
    <inertial><origin xyz="0 0 0.195" rpy="0 0 0"/><mass value="2.3"/>
      <inertia ixx="0.0303169" ixy="0" ixz="0" iyy="0.0303169" iyz="0" izz="0.00232875"/></inertial>
    <collision><origin xyz="0 0 0.195" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.39"/></geometry></collision>
  </link>
  <joint name="j4" type="revolute"><parent link="link3"/><child link="link4"/>
    <origin xyz="0 0.08 0.39" rpy="0 1.5708 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="3.1" effort="28" velocity="3.1"/></joint>
  <link name="link4">
    <inertial><origin xyz="0 0 0.045" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.00129" ixy="0" ixz="0" iyy="0.00129" iyz="0" izz="0.00096"/></inertial>
    <collision><origin xyz="0 0 0.045" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.09"/></geometry></collision>
  </link>
  <joint name="j5" type="revolute"><parent link="link4"/><child link="link5"/>
    <origin xyz="0 0.09 0.09" rpy="0 0 0.2"/><axis xyz="0 0 -1"/>
    <limit lower="-3.1" upper="3.1" effort="28" velocity="3.1"/></joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0.045" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.00129" ixy="0" ixz="0" iyy="0.00129" iyz="0" izz="0.00096"/></inertial>
    <collision><origin xyz="0 0 0.045" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.09"/></geometry></collision>
  </link>
  <joint name="j6" type="revolute"><parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0.09" rpy="0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.1" upper="3.1" effort="28" velocity="3.1"/></joint>
  <link name="link6">
    <inertial><origin xyz="0 0 0.04" rpy="0 0 0"/><mass value="0.25"/>
      <inertia ixx="0.000209896" ixy="0" ixz="0" iyy="0.000209896" iyz="0" izz="0.000153125"/></inertial>
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.035" length="0.08"/></geometry></collision>
  </link>
  <joint name="flange" type="fixed"><parent link="link6"/><child link="tool0"/>
    <origin xyz="0 0 0.08" rpy="0 -1.5708 0"/></joint>
  <link name="tool0"/>
</robot>
