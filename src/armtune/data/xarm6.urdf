<?xml version="1.0"?>
<!--
  UFACTORY xArm6 for armtune, in UFACTORY's own link frames (xarm_ros, xarm_description, xarm6
  default kinematics): every joint turns about its local z axis.

  Numbers:
  * joint origins as in xarm_description, except joint 3, whose xyz is computed to full precision from
    the paper's modified D-H Table 2 (a2 = 289.48866 mm at the joint-2 offset -79.34995 deg):
    (0.28948866 cos(-79.34995 deg), 0.28948866 sin(-79.34995 deg)) = (0.0535003734905841, -0.2845020110736717).
    UFACTORY's file rounds it to (0.0535, -0.2845), 2 um away; the full value makes this file and the
    D-H build of armtune.robot.xarm6() describe the same arm to machine precision.
  * masses and centres of mass: the paper's Table 3 (the centres in these URDF link frames).
  * inertia tensors about the centre of mass: xarm_ros link_inertial/xarm6_type6_HT_BR2.yaml, each scaled
    by (paper mass / UFACTORY mass) with UFACTORY masses 2.3814, 2.2675, 1.875, 1.3192, 1.33854, 0.17 kg.
  * limits: the paper's Table 2; effort 50, 50, 32, 32, 32, 20 N m; velocity 3.14 rad/s.
  * dynamics: damping 1.0 N m s/rad and friction 1.0 N m on every joint, as in xarm_description.
-->
<robot name="xArm6">
  <!-- The base is fixed to the world (2.7 kg, centre of mass (0, 0, 0.09103) m): it carries no
       dynamics, so its inertial is left out. -->
  <link name="link_base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.00015 0.02724 -0.01357" rpy="0 0 0"/>
      <mass value="2.177"/>
      <inertia ixx="0.005353551440329217" ixy="-1.636360964138742e-05" ixz="3.2452968841857728e-06" iyy="0.004599728395061728" iyz="-0.0008120884656084655" izz="0.0032330945679012344"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.0367 -0.2209 0.03356" rpy="0 0 0"/>
      <mass value="2.011"/>
      <inertia ixx="0.025112690423814775" ixy="0.004434399117971334" ixz="0.0005901830474090409" iyy="0.005143902976846747" iyz="-0.004056677001102536" izz="0.02425146271223815"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.06977 0.1135 0.0116" rpy="0 0 0"/>
      <mass value="1.725"/>
      <inertia ixx="0.005840436000000001" ixy="-0.001416524" ixz="0.0008910936" iyy="0.0034937736" iyz="0.0017164164" izz="0.0054810656000000004"/>
    </inertial>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="-0.0002 0.02 -0.026" rpy="0 0 0"/>
      <mass value="1.211"/>
      <inertia ixx="0.004494432989690722" ixy="-6.357015615524561e-06" ixz="-1.301696482716798e-05" iyy="0.0040913844299575505" iyz="-0.0002128429805942996" izz="0.0012331416919345059"/>
    </inertial>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.06387 0.0293 0.0035" rpy="0 0 0"/>
      <mass value="1.206"/>
      <inertia ixx="0.0013188389439239769" ixy="-0.0004060039625263346" ixz="0.00025615449370209334" iyy="0.0016595361513290598" iyz="0.0001179078667802232" izz="0.002102462342552333"/>
    </inertial>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0 -0.00677 -0.01098" rpy="0 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="9.3e-05" ixy="0.0" ixz="0.0" iyy="5.87e-05" iyz="-3.6e-06" izz="0.000132"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="link_base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.267" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="50.0" velocity="3.14"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.059488517353309" upper="2.0943951023931953" effort="50.0" velocity="3.14"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.053500373490584105 -0.2845020110736717 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9269908169872414" upper="0.19198621771937624" effort="32.0" velocity="3.14"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0775 0.3425 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="32.0" velocity="3.14"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6929693744344996" upper="3.141592653589793" effort="32.0" velocity="3.14"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.076 0.097 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="20.0" velocity="3.14"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
</robot>
