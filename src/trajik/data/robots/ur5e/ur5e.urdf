<?xml version="1.0"?>
<!--
  Universal Robots UR5e, kinematics only: base_link, the six joints and the frames flange and tool0.
  Source: UniversalRobots/Universal_Robots_ROS2_Description 2.4.5, urdf/ur_macro.xacro expanded by
  hand with config/ur5e/default_kinematics.yaml (UR's nominal kinematics, the DH table
  d1 = 0.1625, a2 = -0.425, a3 = -0.3922, d4 = 0.1333, d5 = 0.0997, d6 = 0.0996 m) and
  config/ur5e/joint_limits.yaml (from the UR5e user manual: +-360 deg, 180 deg/s; the elbow range
  halved to +-180 deg there, as the arm's own construction stops it near +-pi), BSD-3-Clause
  (LICENSE beside this file). tf_prefix empty, safety limits off; visual, collision and inertial
  elements, the base and ft_frame branches left out.
-->
<robot name="ur5e">
  <link name="base_link" />
  <link name="base_link_inertia" />
  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link" />
    <child link="base_link_inertia" />
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793" />
  </joint>
  <link name="shoulder_link" />
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link_inertia" />
    <child link="shoulder_link" />
    <origin xyz="0 0 0.1625" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.141592653589793" />
  </joint>
  <link name="upper_arm_link" />
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link" />
    <child link="upper_arm_link" />
    <origin xyz="0 0 0" rpy="1.570796327 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.141592653589793" />
  </joint>
  <link name="forearm_link" />
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link" />
    <child link="forearm_link" />
    <origin xyz="-0.425 0 0" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150.0" velocity="3.141592653589793" />
  </joint>
  <link name="wrist_1_link" />
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link" />
    <child link="wrist_1_link" />
    <origin xyz="-0.3922 0 0.1333" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793" />
  </joint>
  <link name="wrist_2_link" />
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link" />
    <child link="wrist_2_link" />
    <origin xyz="0 -0.0997 -2.044881182297852e-11" rpy="1.570796327 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793" />
  </joint>
  <link name="wrist_3_link" />
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link" />
    <child link="wrist_3_link" />
    <origin xyz="0 0.09959999999999999 -2.042830148012698e-11" rpy="1.570796326589793 3.141592653589793 3.141592653589793" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793" />
  </joint>
  <link name="flange" />
  <joint name="wrist_3-flange" type="fixed">
    <parent link="wrist_3_link" />
    <child link="flange" />
    <origin xyz="0 0 0" rpy="0 -1.5707963267948966 -1.5707963267948966" />
  </joint>
  <link name="tool0" />
  <joint name="flange-tool0" type="fixed">
    <parent link="flange" />
    <child link="tool0" />
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 1.5707963267948966" />
  </joint>
</robot>
