<?xml version="1.0"?>
<!--
  flexible_base_2r: planar 2R arm on a 1-DOF rotational flexible base (the experiment
  setup of the reference paper). Motion in the x-y plane, axes along z.
  Base: 10 kg, Izz = 2.0, Ixx = Iyy = 1.0 kg m^2. Links: 0.5 m / 2.0 kg and 0.4 m / 1.0 kg
  thin rods (Iyy = Izz = m l^2/12, Ixx = m r^2/2, r = 0.03 m).
  The base rotation, its stiffness and damping are NOT in this file; the case file adds them.
  Numbers: plausible published-style numbers (textbook / paper-style values chosen
  for a reference benchmark, not measured from real hardware).
  Rigid bodies only: passive coordinates (base dofs, stiffness, damping, passive
  joints) are declared in the case files under problems/.
-->
<robot name="flexible_base_2r">
  <!-- Flexible base (root). The 1-DOF rotational spring/damper is declared in the case file. -->
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="2"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="5" velocity="3"/>
  </joint>
  <!-- 0.5 m thin rod along +x, 2.0 kg -->
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.04166666667" iyz="0" izz="0.04166666667"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="5" velocity="3"/>
  </joint>
  <!-- 0.4 m thin rod along +x, 1.0 kg -->
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00045" ixy="0" ixz="0" iyy="0.01333333333" iyz="0" izz="0.01333333333"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
  <!-- End-effector frame (no inertial). At q = 0 it is at (1.2, 0, 0) in the base frame. -->
  <link name="tip"/>
</robot>
