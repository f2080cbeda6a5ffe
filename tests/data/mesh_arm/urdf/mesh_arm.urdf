<?xml version="1.0"?>
<!--
  mesh_arm: a 3R test arm with visuals of every kind the 3D view draws: a box, a cylinder and a
  sphere (URDF primitives), an ASCII STL mesh by package:// URI with a scale, an OBJ mesh by a
  relative path, a visual on a fixed child link (its link frame is not its joint's frame), and a
  link without visuals (drawn as a stick). 6 visuals in all. Inertias: rough, physical.
-->
<robot name="mesh_arm">
  <material name="steel"><color rgba="0.6 0.6 0.65 1"/></material>
  <link name="base_link">
    <inertial>
      <mass value="10"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.15" iyz="0" izz="0.2"/>
    </inertial>
    <visual>
      <geometry><box size="0.4 0.3 0.2"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.4"/></geometry>
      <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.05 0 0.04" rpy="0.3 0 0.2"/>
      <geometry><mesh filename="package://mesh_arm/meshes/wedge.stl" scale="1 1.5 2"/></geometry>
    </visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.012"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.04"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><mesh filename="../meshes/cap.obj"/></geometry>
      <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
  </link>
  <joint name="camera_mount" type="fixed">
    <parent link="link2"/>
    <child link="camera"/>
    <origin xyz="0.1 0 0.05" rpy="0 0 0.5"/>
  </joint>
  <link name="camera">
    <inertial>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0.02 0 0.01" rpy="0 0 0"/>
      <geometry><box size="0.04 0.03 0.02"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.12 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
