<?xml version="1.0"?>
<!--
  flexible_arm_2link: planar (x-y, axes z) 2-link flexible arm, lumped-parameter model
  (Yoshikawa and Hosoda's virtual rigid links and passive joints): each flexible link is a
  chain of 2 rigid segments joined at mid-span by one passive virtual elastic revolute joint,
  which keeps the first bending mode of each link and drops the higher ones.
  Link 1: 0.8 m aluminium, 2 x (0.4 m, 0.6 kg). Link 2: 0.6 m, 2 x (0.3 m, 0.3 kg), plus a
  0.5 kg motor/hub (sphere r = 0.02 m) folded into link2_seg1 at its origin (parallel axis).
  Segments: thin rods, Iyy = Izz = m l^2/12, Ixx = m r^2/2 (r = 0.03 m).
  Virtual joints *_flex: passive (effort 0); the case file gives their stiffness and damping.
  No gravity effect intended (horizontal plane).
  Numbers: plausible published-style values chosen for a reference benchmark, not measured.
  Rigid bodies only: passive coordinates (stiffness, damping, which joints are passive) are
  declared in the case files under problems/.
-->
<robot name="flexible_arm_2link">
  <!-- Fixed base (nominal 5 kg inertial, cylinder r = 0.1 m, h = 0.1 m) -->
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.01666666667" ixy="0" ixz="0" iyy="0.01666666667" iyz="0" izz="0.025"/>
    </inertial>
  </link>
  <link name="link1_seg1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00027" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/>
    </inertial>
  </link>
  <link name="link1_seg2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00027" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/>
    </inertial>
  </link>
  <link name="link2_seg1">
    <inertial>
      <origin xyz="0.05625 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.000215" ixy="0" ixz="0" iyy="0.00654875" iyz="0" izz="0.00654875"/>
    </inertial>
  </link>
  <link name="link2_seg2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000135" ixy="0" ixz="0" iyy="0.00225" iyz="0" izz="0.00225"/>
    </inertial>
  </link>
  <link name="tip"/>
  <!-- active shoulder joint -->
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1_seg1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="3.0"/>
  </joint>
  <!-- passive virtual elastic joint of link 1 (mid-span) -->
  <joint name="link1_flex" type="revolute">
    <parent link="link1_seg1"/>
    <child link="link1_seg2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="0" velocity="100"/>
  </joint>
  <!-- active elbow joint -->
  <joint name="joint2" type="revolute">
    <parent link="link1_seg2"/>
    <child link="link2_seg1"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="3.0"/>
  </joint>
  <!-- passive virtual elastic joint of link 2 (mid-span) -->
  <joint name="link2_flex" type="revolute">
    <parent link="link2_seg1"/>
    <child link="link2_seg2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="0" velocity="100"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link2_seg2"/>
    <child link="tip"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
</robot>
