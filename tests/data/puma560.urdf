<?xml version="1.0"?>
<!-- PUMA 560, written by hand from its standard DH table (docs/theory.md §2): d1 = 0,
     a = (0, 0.4318, 0.0203, 0, 0, 0) m, d = (0, 0, 0.15005, 0.4318, 0, 0) m,
     alpha = (90, 0, -90, 90, -90, 0) deg, no joint offsets.
     Link i is DH frame i-1 turned by q_i about its z axis; joint q(i+1) sits at
     Tz(d_i) Tx(a_i) Rx(alpha_i) in link i, which is DH frame i. As the last row has
     d6 = a6 = alpha6 = 0, link6 is DH frame 6, the tool frame. Limits: the widely used ranges (deg) -160..160, -225..45, -45..225,
     -110..170, -100..100, -266..266, here in rad. Inertias and the transmission are only there
     to be ignored by kinematics. -->
<robot name="puma560">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
  <link name="link1"/>
  <link name="link2">
    <inertial>
      <origin xyz="-0.3638 0.006 0.2275"/>
      <mass value="17.4"/>
      <inertia ixx="0.13" ixy="0" ixz="0" iyy="0.524" iyz="0" izz="0.539"/>
    </inertial>
  </link>
  <link name="link3"/>
  <link name="link4"/>
  <link name="link5"/>
  <link name="link6"/>

  <joint name="q1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.792526803190927" upper="2.792526803190927" effort="97.6" velocity="8"/>
  </joint>
  <joint name="q2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9269908169872414" upper="0.7853981633974483" effort="186.4" velocity="10"/>
  </joint>
  <joint name="q3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4318 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="3.9269908169872414" effort="89.4" velocity="10"/>
  </joint>
  <joint name="q4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0203 0 0.15005" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.9198621771937625" upper="2.9670597283903604" effort="24.2" velocity="10"/>
  </joint>
  <joint name="q5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.4318" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7453292519943295" upper="1.7453292519943295" effort="20.1" velocity="10"/>
  </joint>
  <joint name="q6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.642575810304916" upper="4.642575810304916" effort="21.3" velocity="10"/>
  </joint>

  <transmission name="q1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="q1">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="q1_motor">
      <mechanicalReduction>62.6</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
