<?xml version="1.0"?>
<!-- A 3-link planar arm (joints about z) on a 300 kg satellite "bus".
     Links: 0.8 m, 0.8 m, 0.5 m; masses 8, 8, 4 kg; CoM at mid-length; inertias about the
     link CoM (slender rods, Izz = m L^2 / 12). The arm is mounted 0.6 m along the bus x
     axis; the tool frame "tool0" is at the tip of link 3. The "world" link is a dummy root
     that a floating-base model drops (base_link = "bus"). -->
<robot name="planar_arm">
  <link name="world"/>
  <joint name="world_to_bus" type="fixed">
    <parent link="world"/>
    <child link="bus"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="bus">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="300.0"/>
      <inertia ixx="45.0" iyy="45.0" izz="45.0" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="bus"/>
    <child link="upper_arm"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="200" velocity="2"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.01" iyy="0.4267" izz="0.4267" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="200" velocity="2"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.01" iyy="0.4267" izz="0.4267" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="wrist" type="continuous">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.005" iyy="0.0833" izz="0.0833" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="hand"/>
    <child link="tool0"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
