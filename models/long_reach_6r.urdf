<?xml version="1.0"?>
<!--
  long_reach_6r: UR5-like 6R arm mounted on the tip of a long flexible boom
  (long-reach manipulator). Only rigid bodies: the root link boom_tip is the boom's
  end body (50 kg, 0.4 m cube); the boom's 6-DOF visco-elastic deflection is declared in
  the case file. Gravity acts along -z in the cases.
  Kinematics, masses and COMs as in ur_description (UR5); inertias from the
  ur_description cylinder macro (symmetry axis z), except that the wrist_1 / wrist_2
  radius is 0.06 m instead of the 0.6 m typo in ur_description.
  Numbers: plausible published-style numbers (textbook / paper-style values chosen
  for a reference benchmark, not measured from real hardware).
  Rigid bodies only: passive coordinates (base dofs, stiffness, damping, passive
  joints) are declared in the case files under problems/.
-->
<robot name="long_reach_6r">
  <!-- Tip body of the long flexible boom (root): 50 kg, 0.4 m cube. The boom's 6-DOF visco-elasticity is in the case file. -->
  <link name="boom_tip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="50"/>
      <inertia ixx="1.333333333" ixy="0" ixz="0" iyy="1.333333333" iyz="0" izz="1.333333333"/>
    </inertial>
  </link>
  <!-- Arm base on the top face of the boom tip body. -->
  <joint name="mount_joint" type="fixed">
    <parent link="boom_tip"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
  <!-- UR5 base: cylinder r = 0.06 m, l = 0.05 m -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.004433333333" ixy="0" ixz="0" iyy="0.004433333333" iyz="0" izz="0.0072"/>
    </inertial>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="150" velocity="3.15"/>
  </joint>
  <!-- cylinder r = 0.06 m, l = 0.15 m -->
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.7"/>
      <inertia ixx="0.0102675" ixy="0" ixz="0" iyy="0.0102675" iyz="0" izz="0.00666"/>
    </inertial>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0.13585 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="150" velocity="3.15"/>
  </joint>
  <!-- cylinder r = 0.06 m, l = 0.56 m -->
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="0 0 0.28" rpy="0 0 0"/>
      <mass value="8.393"/>
      <inertia ixx="0.2268907667" ixy="0" ixz="0" iyy="0.2268907667" iyz="0" izz="0.0151074"/>
    </inertial>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 -0.1197 0.425" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="150" velocity="3.15"/>
  </joint>
  <!-- cylinder r = 0.06 m, l = 0.5 m -->
  <link name="forearm_link">
    <inertial>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <mass value="2.275"/>
      <inertia ixx="0.04944333333" ixy="0" ixz="0" iyy="0.04944333333" iyz="0" izz="0.004095"/>
    </inertial>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0.39225" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="28" velocity="3.2"/>
  </joint>
  <!-- cylinder r = 0.06 m, l = 0.12 m (ur_description has r = 0.6 here, a known typo) -->
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.219"/>
      <inertia ixx="0.0025599" ixy="0" ixz="0" iyy="0.0025599" iyz="0" izz="0.0021942"/>
    </inertial>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0.093 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="28" velocity="3.2"/>
  </joint>
  <!-- cylinder r = 0.06 m, l = 0.12 m (ur_description has r = 0.6 here, a known typo) -->
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.219"/>
      <inertia ixx="0.0025599" ixy="0" ixz="0" iyy="0.0025599" iyz="0" izz="0.0021942"/>
    </inertial>
  </link>
  <!-- continuous joint: unbounded angle (Pinocchio represents it with cos/sin, nq = nv + 1) -->
  <joint name="wrist_3_joint" type="continuous">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="28" velocity="3.2"/>
  </joint>
  <!-- cylinder r = 0.0375 m, l = 0.0345 m -->
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1879"/>
      <inertia ixx="8.4695925e-05" ixy="0" ixz="0" iyy="8.4695925e-05" iyz="0" izz="0.0001321171875"/>
    </inertial>
  </link>
  <joint name="ee_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0.0823 0" rpy="0 0 1.5707963267948966"/>
  </joint>
  <!-- End-effector (tool flange) frame, no inertial -->
  <link name="tool0"/>
</robot>
