<?xml version="1.0"?>
<!-- A 1 kg cart on a horizontal rail: one prismatic joint along x, gravity across it. -->
<robot name="slider">
  <link name="rail"/>
  <link name="cart">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="rail"/>
    <child link="cart"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="1.0" effort="100.0" velocity="10.0"/>
  </joint>
</robot>
