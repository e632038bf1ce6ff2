<?xml version="1.0"?>
<!--
  ILLUSTRATIVE MST-M3F leg: a yaw-pitch-pitch chain with L = [0.050, 0.059, 0.106] m.
  It reproduces the paper's velocity number only (theta = [-0.506, 1.573, -2.412] rad,
  theta_dot = [7.3, 6.8, 6.8] rad/s gives a foot velocity of about (1.012, 0.961) m/s);
  it is NOT the real MST-M3F, whose dimensions are not published (physics-model.md section 5).
  The joint position limits are invented for illustration; the velocity limits are the
  paper's optimal joint rates. Same leg as the DH table in crates/ftfof-profile/profiles/mst-m3f.toml.
  Base frame: x forward along the wall, y lateral, z out of the wall.
-->
<robot name="mst_m3f_leg_illustrative">
  <link name="base_link"/>
  <link name="coxa"/>
  <link name="femur"/>
  <link name="tibia"/>
  <link name="foot"/>
  <joint name="hip_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="coxa"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8" upper="2.6" velocity="7.3" effort="1.0"/>
  </joint>
  <joint name="hip_pitch" type="revolute">
    <parent link="coxa"/>
    <child link="femur"/>
    <origin xyz="0.050 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="knee_pitch" type="revolute">
    <parent link="femur"/>
    <child link="tibia"/>
    <origin xyz="0.059 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.9" upper="0.0" velocity="6.8" effort="1.0"/>
  </joint>
  <joint name="foot_fixed" type="fixed">
    <parent link="tibia"/>
    <child link="foot"/>
    <origin xyz="0.106 0 0" rpy="0 0 0"/>
  </joint>
</robot>
