<?xml version="1.0"?>
<!--
  UR5e, written for lhvp from Universal Robots' published standard DH parameters:
  d1 0.1625, a2 -0.425, a3 -0.3922, d4 0.1333, d5 0.0997, d6 0.0996 m;
  alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]; +-360 deg on every joint.
  Each DH row Rz(theta) Tz(d) Tx(a) Rx(alpha) becomes: joint i at origin
  xyz = (a_{i-1}, -d_i sin(alpha_{i-1}), d_i cos(alpha_{i-1})), rpy = (alpha_{i-1}, 0, 0),
  axis z; so FK of this URDF equals the DH product (a test checks it).
  ASSUMPTION (lhvp): a wrist camera on the flange, optical axis along the flange z;
  capsule collision envelopes; <limit velocity> is the published 180 deg/s.
-->
<robot name="ur5e">
  <link name="base_link"/>
  <link name="shoulder_link"/>
  <link name="upper_arm_link"/>
  <link name="forearm_link"/>
  <link name="wrist_1_link"/>
  <link name="wrist_2_link"/>
  <link name="wrist_3_link"/>
  <link name="flange"/>
  <link name="wrist_camera_optical"/>
  <joint name="shoulder_pan" type="revolute"><parent link="base_link"/><child link="shoulder_link"/><origin xyz="0.000000 0.000000 0.162500" rpy="0.0000000000000000 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/></joint>
  <joint name="shoulder_lift" type="revolute"><parent link="shoulder_link"/><child link="upper_arm_link"/><origin xyz="0.000000 0.000000 0.000000" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper_arm_link"/><child link="forearm_link"/><origin xyz="-0.425000 0.000000 0.000000" rpy="0.0000000000000000 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/></joint>
  <joint name="wrist_1" type="revolute"><parent link="forearm_link"/><child link="wrist_1_link"/><origin xyz="-0.392200 0.000000 0.133300" rpy="0.0000000000000000 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/></joint>
  <joint name="wrist_2" type="revolute"><parent link="wrist_1_link"/><child link="wrist_2_link"/><origin xyz="0.000000 -0.099700 0.000000" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/></joint>
  <joint name="wrist_3" type="revolute"><parent link="wrist_2_link"/><child link="wrist_3_link"/><origin xyz="0.000000 0.099600 0.000000" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/></joint>
  <joint name="flange_fixed" type="fixed"><parent link="wrist_3_link"/><child link="flange"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <joint name="camera_fixed" type="fixed"><parent link="flange"/><child link="wrist_camera_optical"/><origin xyz="0 0 0.03" rpy="0 0 0"/></joint>
</robot>
