<?xml version='1.0' encoding='utf-8'?>
<!-- Written by spacetime.compass_walker_urdf(CompassWalkerParameters(hip_mass=10.0, leg_mass=5.0, a=0.5, b=0.5, stance_a=0.485, stance_b=0.485, swing_a=None, swing_b=None)); regenerate rather than edit. -->
<robot name="compass_walker">
  <link name="stance_leg">
    <inertial>
      <origin xyz="0.0 0.0 0.485" rpy="0.0 -0.0 0.0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
    <visual name="stance_rod">
      <geometry>
        <cylinder radius="0.015" length="0.97"/>
      </geometry>
      <origin xyz="0.0 0.0 0.485" rpy="0.0 -0.0 0.0"/>
      <material name="leg">
        <color rgba="0.2 0.4 0.8 1.0"/>
      </material>
    </visual>
    <visual name="stance_mass">
      <geometry>
        <sphere radius="0.0512992784003009"/>
      </geometry>
      <origin xyz="0.0 0.0 0.485" rpy="0.0 -0.0 0.0"/>
      <material name="mass">
        <color rgba="0.15 0.15 0.15 1.0"/>
      </material>
    </visual>
  </link>
  <link name="hip">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="10.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
    <visual name="hip_mass">
      <geometry>
        <sphere radius="0.06463304070095652"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="mass">
        <color rgba="0.15 0.15 0.15 1.0"/>
      </material>
    </visual>
  </link>
  <link name="swing_leg">
    <inertial>
      <origin xyz="0.0 0.0 -0.5" rpy="0.0 -0.0 0.0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
    <visual name="swing_rod">
      <geometry>
        <cylinder radius="0.015" length="1.0"/>
      </geometry>
      <origin xyz="0.0 0.0 -0.5" rpy="0.0 -0.0 0.0"/>
      <material name="swing_leg">
        <color rgba="0.85 0.35 0.2 1.0"/>
      </material>
    </visual>
    <visual name="swing_mass">
      <geometry>
        <sphere radius="0.0512992784003009"/>
      </geometry>
      <origin xyz="0.0 0.0 -0.5" rpy="0.0 -0.0 0.0"/>
      <material name="mass">
        <color rgba="0.15 0.15 0.15 1.0"/>
      </material>
    </visual>
  </link>
  <link name="stance_foot"/>
  <link name="swing_foot"/>
  <joint name="stance_foot_mount" type="fixed">
    <parent link="stance_leg"/>
    <child link="stance_foot"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
  </joint>
  <joint name="hip_mount" type="fixed">
    <parent link="stance_leg"/>
    <child link="hip"/>
    <origin xyz="0.0 0.0 0.97" rpy="0.0 -0.0 0.0"/>
  </joint>
  <joint name="hip_joint" type="revolute">
    <parent link="hip"/>
    <child link="swing_leg"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="1000.0" velocity="100.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="swing_foot_mount" type="fixed">
    <parent link="swing_leg"/>
    <child link="swing_foot"/>
    <origin xyz="0.0 0.0 -1.0" rpy="0.0 -0.0 0.0"/>
  </joint>
  <material name="leg">
    <color rgba="0.2 0.4 0.8 1.0"/>
  </material>
  <material name="swing_leg">
    <color rgba="0.85 0.35 0.2 1.0"/>
  </material>
  <material name="mass">
    <color rgba="0.15 0.15 0.15 1.0"/>
  </material>
</robot>
