<?xml version="1.0"?>
<!--
  macro_mini: planar macro-mini manipulator (analysis only). A large, slow 2R macro arm
  (1.5 m / 20 kg, 1.2 m / 15 kg) carrying a small, fast 2R mini arm (0.3 m / 1.0 kg,
  0.2 m / 0.5 kg). Fixed base, motion in the x-y plane, axes along z.
  Links are thin rods (Iyy = Izz = m l^2/12, Ixx = m r^2/2, r = 0.03 m).
  Numbers: plausible published-style numbers (textbook / paper-style values chosen
  for a reference benchmark, not measured from real hardware).
  Rigid bodies only: passive coordinates (base dofs, stiffness, damping, passive
  joints) are declared in the case files under problems/.
-->
<robot name="macro_mini">
  <!-- Fixed base (nominal 20 kg inertial, cylinder r = 0.3 m, h = 0.5 m) -->
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="20"/>
      <inertia ixx="0.8666666667" ixy="0" ixz="0" iyy="0.8666666667" iyz="0" izz="0.9"/>
    </inertial>
  </link>
  <joint name="macro_joint1" type="revolute">
    <parent link="base"/>
    <child link="macro_link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="200" velocity="1"/>
  </joint>
  <!-- macro link 1: 1.5 m thin rod, 20 kg -->
  <link name="macro_link1">
    <inertial>
      <origin xyz="0.75 0 0" rpy="0 0 0"/>
      <mass value="20"/>
      <inertia ixx="0.009" ixy="0" ixz="0" iyy="3.75" iyz="0" izz="3.75"/>
    </inertial>
  </link>
  <joint name="macro_joint2" type="revolute">
    <parent link="macro_link1"/>
    <child link="macro_link2"/>
    <origin xyz="1.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="150" velocity="1"/>
  </joint>
  <!-- macro link 2: 1.2 m thin rod, 15 kg -->
  <link name="macro_link2">
    <inertial>
      <origin xyz="0.6 0 0" rpy="0 0 0"/>
      <mass value="15"/>
      <inertia ixx="0.00675" ixy="0" ixz="0" iyy="1.8" iyz="0" izz="1.8"/>
    </inertial>
  </link>
  <joint name="mini_joint1" type="revolute">
    <parent link="macro_link2"/>
    <child link="mini_link1"/>
    <origin xyz="1.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="4"/>
  </joint>
  <!-- mini link 1: 0.3 m thin rod, 1.0 kg -->
  <link name="mini_link1">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00045" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/>
    </inertial>
  </link>
  <joint name="mini_joint2" type="revolute">
    <parent link="mini_link1"/>
    <child link="mini_link2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="5" velocity="4"/>
  </joint>
  <!-- mini link 2: 0.2 m thin rod, 0.5 kg -->
  <link name="mini_link2">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.001666666667" iyz="0" izz="0.001666666667"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="mini_link2"/>
    <child link="tip"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
  <!-- End-effector frame (no inertial). At q = 0 it is at (3.2, 0, 0). -->
  <link name="tip"/>
</robot>
