<?xml version="1.0"?>
<!-- A 6-joint arm with a two-finger gripper on a 400 kg satellite "bus" (a 1.2 m cube,
     96 kg m^2 on each axis). Shoulder yaw and pitch, elbow pitch, wrist roll (continuous),
     wrist pitch and roll; links 0.15, 0.7, 0.6, 0.2, 0.1 m; 7, 6, 4, 2, 1.5 kg. The
     fingers slide 0-0.04 m and the second mimics the first, as grippers are written: the
     scenario freezes both ([model] fixed_joints). The tool frame "tcp" is between the
     fingers. Meshes are left out. -->
<robot name="gripper_arm">
  <link name="bus">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="400.0"/>
      <inertia ixx="96.0" iyy="96.0" izz="96.0" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="bus"/>
    <child link="shoulder"/>
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="120" velocity="1.0"/>
  </joint>
  <link name="shoulder">
    <inertial>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="7.0"/>
      <inertia ixx="0.03" iyy="0.03" izz="0.02" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.3" upper="2.2" effort="120" velocity="1.0"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.35 0 0" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.01" iyy="0.25" izz="0.25" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.7 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.7" upper="0.0" effort="80" velocity="1.0"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.006" iyy="0.12" izz="0.12" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="wrist_roll" type="continuous">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <link name="wrist">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.002" iyy="0.007" izz="0.007" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="wrist_pitch" type="revolute">
    <parent link="wrist"/>
    <child link="hand"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="30" velocity="1.5"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="hand_roll" type="revolute">
    <parent link="hand"/>
    <child link="palm"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="20" velocity="2.0"/>
  </joint>
  <link name="palm">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0008" iyy="0.0008" izz="0.0008" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="finger_1" type="prismatic">
    <parent link="palm"/>
    <child link="finger_1_link"/>
    <origin xyz="0.06 0.01 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>
  <link name="finger_1_link">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="2e-05" iyy="2e-05" izz="2e-05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="finger_2" type="prismatic">
    <parent link="palm"/>
    <child link="finger_2_link"/>
    <origin xyz="0.06 -0.01 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.1"/>
    <mimic joint="finger_1" multiplier="1" offset="0"/>
  </joint>
  <link name="finger_2_link">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="2e-05" iyy="2e-05" izz="2e-05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="tcp_joint" type="fixed">
    <parent link="palm"/>
    <child link="tcp"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tcp"/>
</robot>
