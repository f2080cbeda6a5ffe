<?xml version="1.0"?>
<!-- A 2R arm on a chaser body whose revolute joints have no <limit>, as SPART's example space
     robot has them (urdfdom refuses such joints): tests/model/test_urdf_file.py. -->
<robot name="limitless_2r">
  <link name="chaser"><inertial><mass value="150.0"/><origin xyz="0 0 0"/>
    <inertia ixx="20" ixy="0" ixz="0" iyy="25" iyz="0" izz="30"/></inertial></link>
  <link name="upper"><inertial><mass value="4.0"/><origin xyz="0.25 0 0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.09"/></inertial></link>
  <link name="fore"><inertial><mass value="2.5"/><origin xyz="0.2 0 0"/>
    <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.04"/></inertial></link>
  <link name="hand"/>
  <joint name="shoulder" type="revolute"><parent link="chaser"/><child link="upper"/>
    <origin xyz="0.6 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/></joint>
  <joint name="wrist" type="fixed"><parent link="fore"/><child link="hand"/>
    <origin xyz="0.4 0 0"/></joint>
</robot>
