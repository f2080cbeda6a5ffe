<?xml version="1.0"?>
<!--
  flexible_arm_2link: planar (x-y, axes z) 2-link flexible arm, lumped-parameter
  (Yoshikawa-Hosoda style) model. Each flexible link is a chain of 3 rigid segments
  joined by 2 passive virtual elastic revolute joints.
  Link 1: 0.8 m aluminium, 3 x (0.8/3 m, 0.4 kg). Link 2: 0.6 m, 3 x (0.2 m, 0.2 kg),
  plus a 0.5 kg motor/hub point mass folded into link2_seg1 at its origin.
  Segments: thin rods, Iyy = Izz = m l^2/12, Ixx = m r^2/2 (r = 0.03 m).
  Virtual joints *_flex*: passive, effort 0; the case file gives their stiffness
  k = EI / l_seg with EI = 40 N m^2 (link 1) and 15 N m^2 (link 2).
  No gravity effect intended.
  Numbers: plausible published-style numbers (textbook / paper-style values chosen
  for a reference benchmark, not measured from real hardware).
  Rigid bodies only: passive coordinates (base dofs, stiffness, damping, passive
  joints) are declared in the case files under problems/.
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
  <!-- active joint 1 -->
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1_seg1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="3"/>
  </joint>
  <!-- link 1 segment 1: 0.8/3 m, 0.4 kg -->
  <link name="link1_seg1">
    <inertial>
      <origin xyz="0.13333333333333333 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00018" ixy="0" ixz="0" iyy="0.00237037037" iyz="0" izz="0.00237037037"/>
    </inertial>
  </link>
  <!-- passive virtual elastic joint (effort 0); stiffness EI/l_seg given in the case file (EI = 40 N m^2) -->
  <joint name="link1_flex1" type="revolute">
    <parent link="link1_seg1"/>
    <child link="link1_seg2"/>
    <origin xyz="0.26666666666666666 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="0" velocity="100"/>
  </joint>
  <!-- link 1 segment 2: 0.8/3 m, 0.4 kg -->
  <link name="link1_seg2">
    <inertial>
      <origin xyz="0.13333333333333333 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00018" ixy="0" ixz="0" iyy="0.00237037037" iyz="0" izz="0.00237037037"/>
    </inertial>
  </link>
  <!-- passive virtual elastic joint (effort 0); stiffness EI/l_seg given in the case file (EI = 40 N m^2) -->
  <joint name="link1_flex2" type="revolute">
    <parent link="link1_seg2"/>
    <child link="link1_seg3"/>
    <origin xyz="0.26666666666666666 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="0" velocity="100"/>
  </joint>
  <!-- link 1 segment 3: 0.8/3 m, 0.4 kg -->
  <link name="link1_seg3">
    <inertial>
      <origin xyz="0.13333333333333333 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00018" ixy="0" ixz="0" iyy="0.00237037037" iyz="0" izz="0.00237037037"/>
    </inertial>
  </link>
  <!-- active joint 2 (end of link 1) -->
  <joint name="joint2" type="revolute">
    <parent link="link1_seg3"/>
    <child link="link2_seg1"/>
    <origin xyz="0.26666666666666666 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="3"/>
  </joint>
  <!-- link 2 segment 1 (0.2 m, 0.2 kg rod, COM 0.1) + 0.5 kg motor/hub at the origin (solid sphere r = 0.02 m); combined COM and parallel-axis inertia -->
  <link name="link2_seg1">
    <inertial>
      <origin xyz="0.028571428571428577 0 0" rpy="0 0 0"/>
      <mass value="0.7"/>
      <inertia ixx="0.00017" ixy="0" ixz="0" iyy="0.002175238095" iyz="0" izz="0.002175238095"/>
    </inertial>
  </link>
  <!-- passive virtual elastic joint (effort 0); stiffness EI/l_seg given in the case file (EI = 15 N m^2) -->
  <joint name="link2_flex1" type="revolute">
    <parent link="link2_seg1"/>
    <child link="link2_seg2"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="0" velocity="100"/>
  </joint>
  <!-- link 2 segment 2: 0.2 m, 0.2 kg -->
  <link name="link2_seg2">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="9e-05" ixy="0" ixz="0" iyy="0.0006666666667" iyz="0" izz="0.0006666666667"/>
    </inertial>
  </link>
  <!-- passive virtual elastic joint (effort 0); stiffness EI/l_seg given in the case file (EI = 15 N m^2) -->
  <joint name="link2_flex2" type="revolute">
    <parent link="link2_seg2"/>
    <child link="link2_seg3"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="0" velocity="100"/>
  </joint>
  <!-- link 2 segment 3: 0.2 m, 0.2 kg -->
  <link name="link2_seg3">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="9e-05" ixy="0" ixz="0" iyy="0.0006666666667" iyz="0" izz="0.0006666666667"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2_seg3"/>
    <child link="tip"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
  <!-- End-effector frame (no inertial). At q = 0 it is at (1.4, 0, 0). -->
  <link name="tip"/>
</robot>
