<?xml version="1.0"?>
<!-- A satellite with three branches, for the URDF and MuJoCo agreement tests.
     * a massless `world` root above the satellite (so the base link must be chosen by name);
     * a solar panel fixed to the satellite (a fixed joint to a link with mass);
     * arm A: four joints (one continuous, one about a non-coordinate axis) and a fixed,
       massless tool frame at its tip (the default end-effector);
     * arm B: two joints and a fixed camera with mass at its tip;
     * an antenna on a continuous joint.
     Inertial frames with rotations (non-zero rpy) and products of inertia throughout. -->
<robot name="branched_satellite">
  <link name="world"/>
  <joint name="world_to_satellite" type="fixed">
    <parent link="world"/><child link="satellite"/>
    <origin xyz="1.0 -2.0 0.5" rpy="0.1 -0.2 0.3"/>
  </joint>

  <link name="satellite">
    <inertial>
      <origin xyz="0.02 -0.01 0.03" rpy="0 0 0"/>
      <mass value="350.0"/>
      <inertia ixx="60.0" iyy="55.0" izz="70.0" ixy="1.5" ixz="-0.8" iyz="0.6"/>
    </inertial>
  </link>

  <joint name="panel_mount" type="fixed">
    <parent link="satellite"/><child link="solar_panel"/>
    <origin xyz="0 0.8 0" rpy="0 0 0.2"/>
  </joint>
  <link name="solar_panel">
    <inertial>
      <origin xyz="0 0.6 0" rpy="0.3 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="2.4" iyy="0.25" izz="2.6" ixy="0.05" ixz="0" iyz="0.02"/>
    </inertial>
  </link>

  <!-- arm A -->
  <joint name="a_joint1" type="revolute">
    <parent link="satellite"/><child link="a_link1"/>
    <origin xyz="0.7 0 0.1" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="100" velocity="2"/>
  </joint>
  <link name="a_link1">
    <inertial>
      <origin xyz="0 0.01 0.15" rpy="0.1 -0.2 0.3"/>
      <mass value="6.0"/>
      <inertia ixx="0.060" iyy="0.055" izz="0.020" ixy="0.002" ixz="-0.001" iyz="0.003"/>
    </inertial>
  </link>
  <joint name="a_joint2" type="revolute">
    <parent link="a_link1"/><child link="a_link2"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="100" velocity="2"/>
  </joint>
  <link name="a_link2">
    <inertial>
      <origin xyz="0 0 0.35" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.210" iyy="0.205" izz="0.015" ixy="0" ixz="0.004" iyz="0"/>
    </inertial>
  </link>
  <joint name="a_joint3" type="continuous">
    <parent link="a_link2"/><child link="a_link3"/>
    <origin xyz="0 0 0.7" rpy="0.2 0 0"/>
    <axis xyz="0 0.6 0.8"/>
  </joint>
  <link name="a_link3">
    <inertial>
      <origin xyz="0.01 0 0.3" rpy="0 0.4 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.125" iyy="0.120" izz="0.010" ixy="0.001" ixz="0" iyz="-0.002"/>
    </inertial>
  </link>
  <joint name="a_joint4" type="revolute">
    <parent link="a_link3"/><child link="a_link4"/>
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0" upper="2.0" effort="50" velocity="3"/>
  </joint>
  <link name="a_link4">
    <inertial>
      <origin xyz="0 0 0.08" rpy="0 0 0.5"/>
      <mass value="2.0"/>
      <inertia ixx="0.006" iyy="0.005" izz="0.003" ixy="0.0003" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="a_tool_mount" type="fixed">
    <parent link="a_link4"/><child link="a_tool"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
  <link name="a_tool"/>

  <!-- arm B -->
  <joint name="b_joint1" type="revolute">
    <parent link="satellite"/><child link="b_link1"/>
    <origin xyz="-0.7 0 0.1" rpy="0 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="100" velocity="2"/>
  </joint>
  <link name="b_link1">
    <inertial>
      <origin xyz="0 0 0.2" rpy="-0.3 0 0.1"/>
      <mass value="4.0"/>
      <inertia ixx="0.055" iyy="0.050" izz="0.012" ixy="-0.001" ixz="0.002" iyz="0"/>
    </inertial>
  </link>
  <joint name="b_joint2" type="revolute">
    <parent link="b_link1"/><child link="b_link2"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="100" velocity="2"/>
  </joint>
  <link name="b_link2">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.024" iyy="0.024" izz="0.006" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="b_camera_mount" type="fixed">
    <parent link="b_link2"/><child link="b_camera"/>
    <origin xyz="0 0 0.3" rpy="0 0.5 0"/>
  </joint>
  <link name="b_camera">
    <inertial>
      <origin xyz="0.03 0 0.02" rpy="0.2 0.1 -0.4"/>
      <mass value="1.5"/>
      <inertia ixx="0.004" iyy="0.003" izz="0.0025" ixy="0.0002" ixz="0" iyz="0.0001"/>
    </inertial>
  </link>

  <!-- antenna -->
  <joint name="c_antenna" type="continuous">
    <parent link="satellite"/><child link="antenna"/>
    <origin xyz="0 -0.6 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="antenna">
    <inertial>
      <origin xyz="0.2 0 0.1" rpy="0 0.3 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.010" iyy="0.030" izz="0.028" ixy="0.001" ixz="0" iyz="0"/>
    </inertial>
  </link>
</robot>
