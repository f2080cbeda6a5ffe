<?xml version="1.0"?>
<!-- A 3R chain whose last joint mimics the second (q3 = -2 q2 + 0.1), plus a fixed tool:
     tests/model/test_locking.py locks it with its master. -->
<robot name="mimic_3r">
  <link name="base"><inertial><mass value="2.0"/><origin xyz="0 0 0.05"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l1"><inertial><mass value="1.0"/><origin xyz="0.2 0 0"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><mass value="0.8"/><origin xyz="0.15 0.01 0"/>
    <inertia ixx="0.001" ixy="0.0001" ixz="0" iyy="0.006" iyz="0" izz="0.006"/></inertial></link>
  <link name="l3"><inertial><mass value="0.5"/><origin xyz="0.1 0 0.02"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.003"/></inertial></link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="20" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0 0" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-2.5" upper="2.5" effort="5" velocity="2"/>
    <mimic joint="j2" multiplier="-2" offset="0.1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l3"/><child link="tool"/>
    <origin xyz="0.2 0 0"/></joint>
</robot>
