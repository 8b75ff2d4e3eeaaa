<?xml version="1.0"?>
<!-- A small arm exercising what the URDF loader must merge or couple: fixed joints at the start,
     in the middle and at the end of the chain, a continuous joint with a non-unit axis, a revolute
     joint that mimics it (theta_wrist = -0.5 theta_elbow + 0.2), a prismatic joint and an
     off-path branch (a camera on a floating joint, which must not matter).
     Coordinates: shoulder, elbow, slide. -->
<robot name="fixed_mimic">
  <link name="world"/>
  <link name="base"/>
  <link name="upper_arm"/>
  <link name="elbow_mount"/>
  <link name="forearm"/>
  <link name="hand"/>
  <link name="finger"/>
  <link name="tcp"/>
  <link name="camera"/>

  <joint name="mount" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.1 -0.2 0.3"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2"/>
  </joint>
  <joint name="spacer" type="fixed">
    <parent link="upper_arm"/>
    <child link="elbow_mount"/>
    <origin xyz="0.3 0 0.02" rpy="0 0.5 0"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="elbow_mount"/>
    <child link="forearm"/>
    <origin xyz="0.05 0 0"/>
    <axis xyz="0 1 1"/>
    <limit effort="5" velocity="3"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.25 0.01 0" rpy="0.2 0 -0.4"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="2" velocity="4"/>
    <mimic joint="elbow" multiplier="-0.5" offset="0.2"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="hand"/>
    <child link="finger"/>
    <origin xyz="0 0 0.05"/>
    <axis xyz="0 0 2"/>
    <limit lower="0" upper="0.1" effort="50" velocity="0.5"/>
  </joint>
  <joint name="tcp_joint" type="fixed">
    <parent link="finger"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.08" rpy="3.141592653589793 0 0"/>
  </joint>
  <joint name="camera_joint" type="floating">
    <parent link="world"/>
    <child link="camera"/>
  </joint>
</robot>
