<?xml version="1.0"?>
<robot name="seven_function_arm">
  <link name="base"/>
  <joint name="shoulder_yaw" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="400" velocity="1.0"/></joint>
  <link name="link1">
    <inertial><origin xyz="0 0 0.075" rpy="0 0 0"/><mass value="6"/>
      <inertia ixx="0.0186" ixy="0" ixz="0" iyy="0.0186" iyz="0" izz="0.0147"/></inertial>
    <collision><origin xyz="0 0 0.075" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.15"/></geometry></collision>
  </link>
  <joint name="shoulder_pitch" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="400" velocity="1.0"/></joint>
  <link name="link2">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="4"/>
      <inertia ixx="0.00755833" ixy="0" ixz="0" iyy="0.00755833" iyz="0" izz="0.00845"/></inertial>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.1"/></geometry></collision>
  </link>
  <joint name="upper_roll" type="revolute"><parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="250" velocity="1.0"/></joint>
  <link name="link3">
    <inertial><origin xyz="0 0 0.2" rpy="0 0 0"/><mass value="5.5"/>
      <inertia ixx="0.0782833" ixy="0" ixz="0" iyy="0.0782833" iyz="0" izz="0.0099"/></inertial>
    <collision><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.4"/></geometry></collision>
  </link>
  <joint name="elbow_pitch" type="revolute"><parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="250" velocity="1.0"/></joint>
  <link name="link4">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="2.5"/>
      <inertia ixx="0.00397396" ixy="0" ixz="0" iyy="0.00397396" iyz="0" izz="0.00378125"/></inertial>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.1"/></geometry></collision>
  </link>
  <joint name="fore_roll" type="revolute"><parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="120" velocity="1.0"/></joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0.175" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.0379167" ixy="0" ixz="0" iyy="0.0379167" iyz="0" izz="0.004375"/></inertial>
    <collision><origin xyz="0 0 0.175" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.35"/></geometry></collision>
  </link>
  <joint name="wrist_pitch" type="revolute"><parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0.35" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="80" velocity="1.0"/></joint>
  <link name="link6">
    <inertial><origin xyz="0 0 0.04" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.0012475" ixy="0" ixz="0" iyy="0.0012475" iyz="0" izz="0.001215"/></inertial>
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry></collision>
  </link>
  <joint name="wrist_roll" type="revolute"><parent link="link6"/><child link="link7"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="60" velocity="1.0"/></joint>
  <link name="link7">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.9"/>
      <inertia ixx="0.00111" ixy="0" ixz="0" iyy="0.00111" iyz="0" izz="0.00072"/></inertial>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></collision>
  </link>
  <joint name="tool_mount" type="fixed"><parent link="link7"/><child link="jaw"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
  <link name="jaw">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.8"/>
      <inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.0012" iyz="0" izz="0.0004"/></inertial>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.06 0.04 0.1"/></geometry></collision>
  </link>
</robot>
