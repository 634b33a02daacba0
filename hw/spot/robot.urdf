<?xml version="1.0"?>
<!--
  Spot with the Spot Arm, written for lhvp from public facts
  (shared reference: spot-sdk "about_spot" and "arm_specification", joint layout
  as in the public spot_description arm macro).

  PUBLISHED values: body 1.10 x 0.50 m; arm joint origins, axes and position
  limits; tool frame 0.19557 m along the wrist x axis; hand camera looks along
  the tool x axis, pitched -9 deg about wrist y.

  lhvp ASSUMPTIONS (not published; change them for your robot):
  - `base_link` is the ground point below the body centre (REP-105 style), and
    the body centre stands 0.52 m above it (standing height 0.84 m overall).
  - body collision is a 1.10 x 0.50 x 0.20 m box; leg links are capsule-like
    cylinders of 0.05 m radius; their lengths follow spot_description.
  - arm link collision primitives are coarse envelopes of the real links.
  - the hand camera sits at the tool frame origin.
  - <limit velocity> is a placeholder (public URDFs carry 1000); the real
    velocity, acceleration and jerk limits are in limits.toml.
  The legs are part of the model (so tools that draw the robot see them) but
  not of the arm chain lhvp moves.
-->
<robot name="spot_with_arm">
  <link name="base_link"/>
  <link name="body">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.10 0.50 0.20"/></geometry>
    </collision>
  </link>
  <joint name="base_to_body" type="fixed">
    <parent link="base_link"/>
    <child link="body"/>
    <origin xyz="0 0 0.52" rpy="0 0 0"/>
  </joint>

  <!-- Legs: hip roll (x), hip pitch (y), knee (y). front_left, front_right, rear_left, rear_right. -->
  <link name="front_left_hip"/>
  <link name="front_left_upper_leg"><collision><origin xyz="0 0 -0.16" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.32"/></geometry></collision></link>
  <link name="front_left_lower_leg"><collision><origin xyz="0 0 -0.17" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.34"/></geometry></collision></link>
  <joint name="front_left_hip_x" type="revolute"><parent link="body"/><child link="front_left_hip"/><origin xyz="0.29785 0.055 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.785" upper="0.785" effort="45" velocity="1000"/></joint>
  <joint name="front_left_hip_y" type="revolute"><parent link="front_left_hip"/><child link="front_left_upper_leg"/><origin xyz="0 0.110945 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.898" upper="2.295" effort="45" velocity="1000"/></joint>
  <joint name="front_left_knee" type="revolute"><parent link="front_left_upper_leg"/><child link="front_left_lower_leg"/><origin xyz="0.025 0 -0.3205" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.793" upper="-0.255" effort="115" velocity="1000"/></joint>

  <link name="front_right_hip"/>
  <link name="front_right_upper_leg"><collision><origin xyz="0 0 -0.16" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.32"/></geometry></collision></link>
  <link name="front_right_lower_leg"><collision><origin xyz="0 0 -0.17" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.34"/></geometry></collision></link>
  <joint name="front_right_hip_x" type="revolute"><parent link="body"/><child link="front_right_hip"/><origin xyz="0.29785 -0.055 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.785" upper="0.785" effort="45" velocity="1000"/></joint>
  <joint name="front_right_hip_y" type="revolute"><parent link="front_right_hip"/><child link="front_right_upper_leg"/><origin xyz="0 -0.110945 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.898" upper="2.295" effort="45" velocity="1000"/></joint>
  <joint name="front_right_knee" type="revolute"><parent link="front_right_upper_leg"/><child link="front_right_lower_leg"/><origin xyz="0.025 0 -0.3205" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.793" upper="-0.255" effort="115" velocity="1000"/></joint>

  <link name="rear_left_hip"/>
  <link name="rear_left_upper_leg"><collision><origin xyz="0 0 -0.16" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.32"/></geometry></collision></link>
  <link name="rear_left_lower_leg"><collision><origin xyz="0 0 -0.17" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.34"/></geometry></collision></link>
  <joint name="rear_left_hip_x" type="revolute"><parent link="body"/><child link="rear_left_hip"/><origin xyz="-0.29785 0.055 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.785" upper="0.785" effort="45" velocity="1000"/></joint>
  <joint name="rear_left_hip_y" type="revolute"><parent link="rear_left_hip"/><child link="rear_left_upper_leg"/><origin xyz="0 0.110945 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.898" upper="2.295" effort="45" velocity="1000"/></joint>
  <joint name="rear_left_knee" type="revolute"><parent link="rear_left_upper_leg"/><child link="rear_left_lower_leg"/><origin xyz="0.025 0 -0.3205" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.793" upper="-0.255" effort="115" velocity="1000"/></joint>

  <link name="rear_right_hip"/>
  <link name="rear_right_upper_leg"><collision><origin xyz="0 0 -0.16" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.32"/></geometry></collision></link>
  <link name="rear_right_lower_leg"><collision><origin xyz="0 0 -0.17" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.34"/></geometry></collision></link>
  <joint name="rear_right_hip_x" type="revolute"><parent link="body"/><child link="rear_right_hip"/><origin xyz="-0.29785 -0.055 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.785" upper="0.785" effort="45" velocity="1000"/></joint>
  <joint name="rear_right_hip_y" type="revolute"><parent link="rear_right_hip"/><child link="rear_right_upper_leg"/><origin xyz="0 -0.110945 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.898" upper="2.295" effort="45" velocity="1000"/></joint>
  <joint name="rear_right_knee" type="revolute"><parent link="rear_right_upper_leg"/><child link="rear_right_lower_leg"/><origin xyz="0.025 0 -0.3205" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.793" upper="-0.255" effort="115" velocity="1000"/></joint>

  <!-- Arm. Origins, axes and position limits are the published ones. -->
  <link name="arm_link_sh0">
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.12"/></geometry></collision>
  </link>
  <link name="arm_link_sh1">
    <!-- upper arm, shoulder to elbow along +x -->
    <collision><origin xyz="0.17 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.34"/></geometry></collision>
  </link>
  <link name="arm_link_el0">
    <!-- forearm, elbow to wrist: (0, 0, 0) to (0.4033, 0, 0.075) -->
    <collision><origin xyz="0.20 0 0.0375" rpy="0 -0.1838 0"/><geometry><box size="0.41 0.08 0.08"/></geometry></collision>
  </link>
  <link name="arm_link_el1"/>
  <link name="arm_link_wr0"/>
  <link name="arm_link_wr1">
    <!-- wrist and gripper, wrist to tool frame along +x -->
    <collision><origin xyz="0.09 0 0" rpy="0 0 0"/><geometry><box size="0.18 0.09 0.07"/></geometry></collision>
  </link>
  <link name="arm_tool"/>
  <link name="hand_camera"/>
  <link name="hand_camera_optical"/>

  <joint name="arm_sh0" type="revolute">
    <parent link="body"/><child link="arm_link_sh0"/>
    <origin xyz="0.292 0 0.188" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.61799" upper="3.14159" effort="90.9" velocity="1000"/>
  </joint>
  <joint name="arm_sh1" type="revolute">
    <parent link="arm_link_sh0"/><child link="arm_link_sh1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="0.52360" effort="181.8" velocity="1000"/>
  </joint>
  <joint name="arm_el0" type="revolute">
    <parent link="arm_link_sh1"/><child link="arm_link_el0"/>
    <origin xyz="0.3385 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="3.14159" effort="90.9" velocity="1000"/>
  </joint>
  <joint name="arm_el1" type="revolute">
    <parent link="arm_link_el0"/><child link="arm_link_el1"/>
    <origin xyz="0.4033 0 0.075" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.79253" upper="2.79253" effort="30.3" velocity="1000"/>
  </joint>
  <joint name="arm_wr0" type="revolute">
    <parent link="arm_link_el1"/><child link="arm_link_wr0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.83260" upper="1.83260" effort="30.3" velocity="1000"/>
  </joint>
  <joint name="arm_wr1" type="revolute">
    <parent link="arm_link_wr0"/><child link="arm_link_wr1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.87979" upper="2.87979" effort="30.3" velocity="1000"/>
  </joint>
  <joint name="arm_tool_fixed" type="fixed">
    <parent link="arm_link_wr1"/><child link="arm_tool"/>
    <origin xyz="0.19557 0 0" rpy="0 0 0"/>
  </joint>
  <!-- Camera body frame (x forward), pitched -9 deg about the wrist y axis. -->
  <joint name="hand_camera_fixed" type="fixed">
    <parent link="arm_tool"/><child link="hand_camera"/>
    <origin xyz="0 0 0" rpy="0 -0.15708 0"/>
  </joint>
  <!-- REP-103 optical frame: z forward, x right, y down. -->
  <joint name="hand_camera_optical_fixed" type="fixed">
    <parent link="hand_camera"/><child link="hand_camera_optical"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
</robot>
