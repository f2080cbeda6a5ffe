<?xml version="1.0"?>
<!--
  planar_3r_satellite: planar free-floating space manipulator. A 40 kg satellite
  carrying a 3R arm (1.0 m / 1.0 m / 0.5 m links, 4 / 3 / 2 kg). Motion in the x-y
  plane, all joint axes along z.
  Links are thin rods along +x: Iyy = Izz = m l^2/12 about the COM,
  Ixx = m r^2/2 with r = 0.03 m. Satellite: Ixx = Iyy = Izz = 6.67 kg m^2.
  Numbers: plausible published-style numbers (textbook / paper-style values chosen
  for a reference benchmark, not measured from real hardware).
  Rigid bodies only: passive coordinates (base dofs, stiffness, damping, passive
  joints) are declared in the case files under problems/.
-->
<robot name="planar_3r_satellite">
  <!-- Free-floating satellite base (root). The planner adds the virtual base joints above it. -->
  <link name="satellite">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="40"/>
      <inertia ixx="6.67" ixy="0" ixz="0" iyy="6.67" iyz="0" izz="6.67"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="satellite"/>
    <child link="link1"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="2"/>
  </joint>
  <!-- 1.0 m thin rod along +x, 4 kg -->
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.3333333333" iyz="0" izz="0.3333333333"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="2"/>
  </joint>
  <!-- 1.0 m thin rod along +x, 3 kg -->
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.00135" ixy="0" ixz="0" iyy="0.25" iyz="0" izz="0.25"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="2"/>
  </joint>
  <!-- 0.5 m thin rod along +x, 2 kg -->
  <link name="link3">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.04166666667" iyz="0" izz="0.04166666667"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <!-- End-effector frame (no inertial). At q = 0 it is at (3.0, 0, 0). -->
  <link name="tip"/>
</robot>
