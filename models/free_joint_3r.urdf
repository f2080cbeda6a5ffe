<?xml version="1.0"?>
<!--
  free_joint_3r: planar 3R arm in the vertical x-y plane (gravity along -y in the
  cases), axes along z, fixed base. joint2 is a free (passive, unactuated) joint in
  the cases (effort 0 here). Links 0.4 / 0.4 / 0.3 m, 1.0 / 0.8 / 0.5 kg thin rods
  (Iyy = Izz = m l^2/12, Ixx = m r^2/2, r = 0.03 m).
  Numbers: plausible published-style numbers (textbook / paper-style values chosen
  for a reference benchmark, not measured from real hardware).
  Rigid bodies only: passive coordinates (base dofs, stiffness, damping, passive
  joints) are declared in the case files under problems/.
-->
<robot name="free_joint_3r">
  <!-- Fixed base (nominal 5 kg inertial, cylinder r = 0.1 m, h = 0.1 m) -->
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.01666666667" ixy="0" ixz="0" iyy="0.01666666667" iyz="0" izz="0.025"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="5"/>
  </joint>
  <!-- 0.4 m thin rod, 1.0 kg -->
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00045" ixy="0" ixz="0" iyy="0.01333333333" iyz="0" izz="0.01333333333"/>
    </inertial>
  </link>
  <!-- FREE (passive, unactuated) joint in the cases: effort 0 -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="0" velocity="5"/>
  </joint>
  <!-- 0.4 m thin rod, 0.8 kg -->
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.00036" ixy="0" ixz="0" iyy="0.01066666667" iyz="0" izz="0.01066666667"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="5"/>
  </joint>
  <!-- 0.3 m thin rod, 0.5 kg -->
  <link name="link3">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.00375" iyz="0" izz="0.00375"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <!-- End-effector frame (no inertial). At q = 0 it is at (1.1, 0, 0). -->
  <link name="tip"/>
</robot>
