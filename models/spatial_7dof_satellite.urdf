<?xml version="1.0"?>
<!--
  spatial_7dof_satellite: spatial free-floating space manipulator. A Franka-Panda-like
  7-DOF arm mounted on the top face of a 200 kg, 1.0 m cube satellite.
  Kinematics (joint origins, axes, limits, effort, velocity) as in franka_description.
  Link masses / COMs: rounded values in the style of the published Panda dynamic
  identification; no hand is included (tip = flange, panda_link8).
  Link inertias: diagonal solid-cylinder approximations of each link's size (about the
  COM, axes parallel to the link frame), not the manufacturer's values.
  Numbers: plausible published-style numbers (textbook / paper-style values chosen
  for a reference benchmark, not measured from real hardware).
  Rigid bodies only: passive coordinates (base dofs, stiffness, damping, passive
  joints) are declared in the case files under problems/.
-->
<robot name="spatial_7dof_satellite">
  <!-- 200 kg, 1.0 m cube satellite (root). I = m (1 + 1)/12 about each axis. -->
  <link name="satellite">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="200"/>
      <inertia ixx="33.33333333" ixy="0" ixz="0" iyy="33.33333333" iyz="0" izz="33.33333333"/>
    </inertial>
  </link>
  <!-- Arm base mounted on the top face of the cube. -->
  <joint name="mount_joint" type="fixed">
    <parent link="satellite"/>
    <child link="panda_link0"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
  </joint>
  <!-- Arm base; inertia of a solid cylinder r = 0.06 m, h = 0.14 m (axis z) -->
  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.04 0 0.06" rpy="0 0 0"/>
      <mass value="0.63"/>
      <inertia ixx="0.001596" ixy="0" ixz="0" iyy="0.001596" iyz="0" izz="0.001134"/>
    </inertial>
  </link>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <!-- inertia of a solid cylinder r = 0.06 m, h = 0.28 m, axis z (link frame) -->
  <link name="panda_link1">
    <inertial>
      <origin xyz="0.0039 0.0021 -0.175" rpy="0 0 0"/>
      <mass value="4.97"/>
      <inertia ixx="0.03694366667" ixy="0" ixz="0" iyy="0.03694366667" iyz="0" izz="0.008946"/>
    </inertial>
  </link>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <!-- inertia of a solid cylinder r = 0.06 m, h = 0.2 m, axis y (link frame) -->
  <link name="panda_link2">
    <inertial>
      <origin xyz="-0.0031 -0.0287 0.0035" rpy="0 0 0"/>
      <mass value="0.65"/>
      <inertia ixx="0.002751666667" ixy="0" ixz="0" iyy="0.00117" iyz="0" izz="0.002751666667"/>
    </inertial>
  </link>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <!-- inertia of a solid cylinder r = 0.06 m, h = 0.25 m, axis z (link frame) -->
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.0275 0.0393 -0.0665" rpy="0 0 0"/>
      <mass value="3.23"/>
      <inertia ixx="0.01972991667" ixy="0" ixz="0" iyy="0.01972991667" iyz="0" izz="0.005814"/>
    </inertial>
  </link>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <!-- inertia of a solid cylinder r = 0.06 m, h = 0.25 m, axis y (link frame) -->
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.0532 0.1044 0.0275" rpy="0 0 0"/>
      <mass value="3.59"/>
      <inertia ixx="0.02192891667" ixy="0" ixz="0" iyy="0.006462" iyz="0" izz="0.02192891667"/>
    </inertial>
  </link>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <!-- inertia of a solid cylinder r = 0.05 m, h = 0.25 m, axis z (link frame) -->
  <link name="panda_link5">
    <inertial>
      <origin xyz="-0.012 0.0411 -0.0384" rpy="0 0 0"/>
      <mass value="1.23"/>
      <inertia ixx="0.007175" ixy="0" ixz="0" iyy="0.007175" iyz="0" izz="0.0015375"/>
    </inertial>
  </link>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>
  <!-- inertia of a solid cylinder r = 0.05 m, h = 0.15 m, axis x (link frame) -->
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.0601 -0.0141 -0.0105" rpy="0 0 0"/>
      <mass value="1.67"/>
      <inertia ixx="0.0020875" ixy="0" ixz="0" iyy="0.004175" iyz="0" izz="0.004175"/>
    </inertial>
  </link>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <!-- inertia of a solid cylinder r = 0.05 m, h = 0.1 m, axis z (link frame) -->
  <link name="panda_link7">
    <inertial>
      <origin xyz="0.0105 -0.0043 0.0616" rpy="0 0 0"/>
      <mass value="0.74"/>
      <inertia ixx="0.001079166667" ixy="0" ixz="0" iyy="0.001079166667" iyz="0" izz="0.000925"/>
    </inertial>
  </link>
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <!-- Flange frame (no inertial) -->
  <link name="panda_link8"/>
  <joint name="tip_joint" type="fixed">
    <parent link="panda_link8"/>
    <child link="tip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <!-- End-effector frame (no inertial), coincides with panda_link8 (flange). No hand. -->
  <link name="tip"/>
</robot>
