<?xml version="1.0"?>
<!-- A two-link planar arm: the README's URDF example. Links 0.5 m and 0.3 m long. -->
<robot name="two_link_arm">
  <link name="base"/>
  <link name="upper_arm"/>
  <link name="forearm"/>
  <link name="flange"/>
  <joint name="shoulder" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="base"/>
    <child link="upper_arm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="1"/>
  </joint>
  <joint name="elbow" type="revolute">
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="1"/>
  </joint>
  <joint name="tool_mount" type="fixed">
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <parent link="forearm"/>
    <child link="flange"/>
  </joint>
</robot>
