<?xml version="1.0"?>
<!-- A hand-written 7-DOF arm on a satellite, for the MuJoCo agreement tests.
     Non-trivial on purpose: the base frame is not at the base CoM, every inertia has
     products of inertia, inertial frames are rotated, joint frames are rotated, one axis is
     not a coordinate axis, joints have (finite) limits, and a visual/collision element is
     present (MuJoCo must ignore it for inertia). SI units, radians. -->
<robot name="arm7_satellite">
  <link name="bus">
    <inertial>
      <origin xyz="0.05 -0.03 0.08" rpy="0.02 -0.01 0.03"/>
      <mass value="450.0"/>
      <inertia ixx="110.0" iyy="95.0" izz="120.0" ixy="2.5" ixz="-1.2" iyz="0.8"/>
    </inertial>
    <visual><geometry><box size="1.4 1.4 1.4"/></geometry></visual>
    <collision><geometry><box size="1.4 1.4 1.4"/></geometry></collision>
  </link>

  <joint name="shoulder_yaw" type="revolute">
    <parent link="bus"/><child link="shoulder"/>
    <origin xyz="0.7 0.1 0.4" rpy="0.1 1.4 -0.05"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="200" velocity="2"/>
  </joint>
  <link name="shoulder">
    <inertial>
      <origin xyz="0.0 0.01 0.12" rpy="0.3 0.0 0.2"/>
      <mass value="7.5"/>
      <inertia ixx="0.090" iyy="0.085" izz="0.030" ixy="0.004" ixz="-0.002" iyz="0.003"/>
    </inertial>
  </link>

  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder"/><child link="upper_arm"/>
    <origin xyz="0 0 0.25" rpy="0 0 0.2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="200" velocity="2"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.01 0.0 0.30" rpy="0 0.1 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.190" iyy="0.185" izz="0.020" ixy="0.003" ixz="0.006" iyz="-0.002"/>
    </inertial>
  </link>

  <joint name="upper_arm_roll" type="revolute">
    <parent link="upper_arm"/><child link="elbow"/>
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="150" velocity="2"/>
  </joint>
  <link name="elbow">
    <inertial>
      <origin xyz="0 -0.02 0.08" rpy="-0.2 0.1 0.4"/>
      <mass value="4.0"/>
      <inertia ixx="0.040" iyy="0.035" izz="0.015" ixy="-0.002" ixz="0.001" iyz="0.002"/>
    </inertial>
  </link>

  <joint name="elbow_pitch" type="revolute">
    <parent link="elbow"/><child link="forearm"/>
    <origin xyz="0 0 0.15" rpy="0.05 0 0"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-2.5" upper="2.5" effort="150" velocity="2"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.0 0.01 0.25" rpy="0.1 0.2 -0.3"/>
      <mass value="3.5"/>
      <inertia ixx="0.080" iyy="0.078" izz="0.010" ixy="0.002" ixz="-0.003" iyz="0.001"/>
    </inertial>
  </link>

  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/><child link="wrist1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="50" velocity="3"/>
  </joint>
  <link name="wrist1">
    <inertial>
      <origin xyz="0.01 0 0.04" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.004" iyy="0.0035" izz="0.002" ixy="0.0002" ixz="0.0001" iyz="-0.0001"/>
    </inertial>
  </link>

  <joint name="wrist_pitch" type="revolute">
    <parent link="wrist1"/><child link="wrist2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0" upper="2.0" effort="50" velocity="3"/>
  </joint>
  <link name="wrist2">
    <inertial>
      <origin xyz="0 0.01 0.03" rpy="0.5 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.003" iyy="0.0028" izz="0.0015" ixy="0.0001" ixz="0" iyz="0.0002"/>
    </inertial>
  </link>

  <joint name="wrist_yaw" type="revolute">
    <parent link="wrist2"/><child link="flange"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="30" velocity="3"/>
  </joint>
  <link name="flange">
    <inertial>
      <origin xyz="0.005 0 0.02" rpy="0 0 0.7"/>
      <mass value="0.8"/>
      <inertia ixx="0.0012" iyy="0.0011" izz="0.0008" ixy="0.00005" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="tool_mount" type="fixed">
    <parent link="flange"/><child link="tool"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
