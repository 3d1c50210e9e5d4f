<?xml version="1.0"?>
<!--
  Franka Emika Panda (FER) with the Franka Hand, written for this project from Franka's published data.

  Kinematics, limits and dynamics: franka_description robots/fer/{kinematics,joint_limits,dynamics}.yaml.
  Inertials: the current official set, franka_description robots/fer/inertials.yaml (arm) and
  end_effectors/franka_hand/inertials.yaml (hand and fingers). Units: m, kg, rad, N, N*m.

  Geometry is primitives only, no meshes:
  - links: Franka's own capsule approximations (franka_arm.xacro / franka_hand.xacro *_sc links) with
    safety_distance 0. A capsule's "length" is the distance between its sphere centres, as in Franka's
    files and in SDFormat. Franka's second hand capsule (z = 0.10, along y) is left out: it envelopes the
    fingers for Franka's self-collision check and would fill the grasp region; the finger boxes model
    the fingers instead.
  - fingers: the four collision boxes per finger of franka_hand.xacro. The right finger is the left one
    turned by pi about the hand's z, so the same boxes in its own frame mirror it correctly.

  Frames: panda_link8 is the flange (link7 + 0.107 z), panda_hand is the flange turned by -pi/4 about z,
  panda_hand_tcp is the tool centre point (hand + 0.1034 z, Franka's default F_T_EE).
-->
<robot name="franka_panda">
  <material name="franka_white"><color rgba="0.93 0.93 0.92 1"/></material>
  <material name="franka_grey"><color rgba="0.35 0.35 0.37 1"/></material>
  <material name="franka_black"><color rgba="0.06 0.06 0.06 1"/></material>

  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.0172 0.0004 0.0745" rpy="0 0 0"/>
      <mass value="2.3966"/>
      <inertia ixx="0.0090" ixy="0.0" ixz="0.0020" iyy="0.0115" iyz="0.0" izz="0.0085"/>
    </inertial>
    <visual>
      <origin xyz="-0.075 0 0.06" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.06" length="0.03"/></geometry>
      <material name="franka_white"/>
    </visual>
    <collision>
      <origin xyz="-0.075 0 0.06" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.06" length="0.03"/></geometry>
    </collision>
  </link>

  <link name="panda_link1">
    <inertial>
      <origin xyz="0.00033 -0.02204 -0.04762" rpy="0 0 0"/>
      <mass value="2.7907"/>
      <inertia ixx="0.01564782655" ixy="0.00000531236" ixz="-0.00003676721" iyy="0.01439883526" iyz="-0.00248480843" izz="0.00500443991"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1915" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.283"/></geometry>
      <material name="franka_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1915" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.283"/></geometry>
    </collision>
  </link>

  <link name="panda_link2">
    <inertial>
      <origin xyz="0.00038 -0.09211 0.01908" rpy="0 0 0"/>
      <mass value="2.5420"/>
      <inertia ixx="0.01662427728" ixy="0.00003086077" ixz="0.00000835940" iyy="0.00462501261" iyz="0.00355899830" izz="0.01545124526"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
      <material name="franka_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>

  <link name="panda_link3">
    <inertial>
      <origin xyz="0.05152 0.01696 -0.02971" rpy="0 0 0"/>
      <mass value="2.2513"/>
      <inertia ixx="0.00631741992" ixy="0.00097309955" ixz="0.00292525834" iyy="0.00866285493" iyz="0.00093469224" izz="0.00657804051"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.145" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.15"/></geometry>
      <material name="franka_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.145" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.15"/></geometry>
    </collision>
  </link>

  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.05113 0.05825 0.01698" rpy="0 0 0"/>
      <mass value="2.2037"/>
      <inertia ixx="0.00784585566" ixy="-0.00339591957" ixz="0.00158704074" iyy="0.00649543136" iyz="-0.00181477884" izz="0.01003079917"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
      <material name="franka_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>

  <link name="panda_link5">
    <inertial>
      <origin xyz="-0.00005 0.03730 -0.09280" rpy="0 0 0"/>
      <mass value="2.2855"/>
      <inertia ixx="0.02297014781" ixy="-0.00000949345" ixz="-0.00002063156" iyy="0.02095060919" iyz="0.00382345782" izz="0.00430606551"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.26" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.10"/></geometry>
      <material name="franka_white"/>
    </visual>
    <visual>
      <origin xyz="0 0.08 -0.13" rpy="0 0 0"/>
      <geometry><capsule radius="0.025" length="0.14"/></geometry>
      <material name="franka_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.26" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.10"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.08 -0.13" rpy="0 0 0"/>
      <geometry><capsule radius="0.025" length="0.14"/></geometry>
    </collision>
  </link>

  <link name="panda_link6">
    <inertial>
      <origin xyz="0.06572 -0.00371 0.00153" rpy="0 0 0"/>
      <mass value="1.353"/>
      <inertia ixx="0.00087964522" ixy="-0.00021487814" ixz="-0.00011911662" iyy="0.00277796968" iyz="0.00001274322" izz="0.00286701969"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><capsule radius="0.05" length="0.08"/></geometry>
      <material name="franka_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><capsule radius="0.05" length="0.08"/></geometry>
    </collision>
  </link>

  <!-- link7's second capsule is given in Franka's link7_sc frame (link7 turned pi/4 about z). -->
  <link name="panda_link7">
    <inertial>
      <origin xyz="0.00089 -0.00044 0.05491" rpy="0 0 0"/>
      <mass value="0.35973"/>
      <inertia ixx="0.00019541063" ixy="0.00000165231" ixz="0.00000148826" iyy="0.00019210361" iyz="-0.00000131132" izz="0.00017936256"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><capsule radius="0.04" length="0.14"/></geometry>
      <material name="franka_grey"/>
    </visual>
    <visual>
      <origin xyz="0.042426406871192854 0.042426406871192854 0.082" rpy="0 1.5707963267948966 0.7853981633974483"/>
      <geometry><capsule radius="0.03" length="0.01"/></geometry>
      <material name="franka_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><capsule radius="0.04" length="0.14"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.042426406871192854 0.042426406871192854 0.082" rpy="0 1.5707963267948966 0.7853981633974483"/>
      <geometry><capsule radius="0.03" length="0.01"/></geometry>
    </collision>
  </link>

  <!-- Flange: a frame only. -->
  <link name="panda_link8"/>

  <link name="panda_hand">
    <inertial>
      <origin xyz="-0.0000376 0.0119128 0.0207260" rpy="0 0 0"/>
      <mass value="0.6544"/>
      <inertia ixx="0.00186" ixy="0.0" ixz="0.0" iyy="0.00030" iyz="-0.00002" izz="0.00174"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.04" length="0.1"/></geometry>
      <material name="franka_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.04" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.04" length="0.1"/></geometry>
    </collision>
  </link>

  <!-- Tool centre point: a frame only. -->
  <link name="panda_hand_tcp"/>

  <link name="panda_leftfinger">
    <inertial>
      <origin xyz="0 0.0152850 0.0219675" rpy="0 0 0"/>
      <mass value="0.0291"/>
      <inertia ixx="0.00000849" ixy="0.0" ixz="0.0" iyy="0.00000853" iyz="-0.00000106" izz="0.00000177"/>
    </inertial>
    <visual name="screw_mount">
      <origin xyz="0 0.0185 0.011" rpy="0 0 0"/>
      <geometry><box size="0.022 0.015 0.020"/></geometry>
      <material name="franka_grey"/>
    </visual>
    <visual name="carriage_sledge">
      <origin xyz="0 0.0068 0.0022" rpy="0 0 0"/>
      <geometry><box size="0.022 0.0088 0.0038"/></geometry>
      <material name="franka_grey"/>
    </visual>
    <visual name="diagonal_finger">
      <origin xyz="0 0.0159 0.02835" rpy="0.5235987755982988 0 0"/>
      <geometry><box size="0.0175 0.007 0.0235"/></geometry>
      <material name="franka_grey"/>
    </visual>
    <visual name="rubber_tip">
      <origin xyz="0 0.00758 0.04525" rpy="0 0 0"/>
      <geometry><box size="0.0175 0.0152 0.0185"/></geometry>
      <material name="franka_black"/>
    </visual>
    <collision name="screw_mount">
      <origin xyz="0 0.0185 0.011" rpy="0 0 0"/>
      <geometry><box size="0.022 0.015 0.020"/></geometry>
    </collision>
    <collision name="carriage_sledge">
      <origin xyz="0 0.0068 0.0022" rpy="0 0 0"/>
      <geometry><box size="0.022 0.0088 0.0038"/></geometry>
    </collision>
    <collision name="diagonal_finger">
      <origin xyz="0 0.0159 0.02835" rpy="0.5235987755982988 0 0"/>
      <geometry><box size="0.0175 0.007 0.0235"/></geometry>
    </collision>
    <collision name="rubber_tip">
      <origin xyz="0 0.00758 0.04525" rpy="0 0 0"/>
      <geometry><box size="0.0175 0.0152 0.0185"/></geometry>
    </collision>
  </link>

  <link name="panda_rightfinger">
    <inertial>
      <origin xyz="0 0.0152850 0.0219675" rpy="0 0 0"/>
      <mass value="0.0291"/>
      <inertia ixx="0.00000849" ixy="0.0" ixz="0.0" iyy="0.00000853" iyz="-0.00000106" izz="0.00000177"/>
    </inertial>
    <visual name="screw_mount">
      <origin xyz="0 0.0185 0.011" rpy="0 0 0"/>
      <geometry><box size="0.022 0.015 0.020"/></geometry>
      <material name="franka_grey"/>
    </visual>
    <visual name="carriage_sledge">
      <origin xyz="0 0.0068 0.0022" rpy="0 0 0"/>
      <geometry><box size="0.022 0.0088 0.0038"/></geometry>
      <material name="franka_grey"/>
    </visual>
    <visual name="diagonal_finger">
      <origin xyz="0 0.0159 0.02835" rpy="0.5235987755982988 0 0"/>
      <geometry><box size="0.0175 0.007 0.0235"/></geometry>
      <material name="franka_grey"/>
    </visual>
    <visual name="rubber_tip">
      <origin xyz="0 0.00758 0.04525" rpy="0 0 0"/>
      <geometry><box size="0.0175 0.0152 0.0185"/></geometry>
      <material name="franka_black"/>
    </visual>
    <collision name="screw_mount">
      <origin xyz="0 0.0185 0.011" rpy="0 0 0"/>
      <geometry><box size="0.022 0.015 0.020"/></geometry>
    </collision>
    <collision name="carriage_sledge">
      <origin xyz="0 0.0068 0.0022" rpy="0 0 0"/>
      <geometry><box size="0.022 0.0088 0.0038"/></geometry>
    </collision>
    <collision name="diagonal_finger">
      <origin xyz="0 0.0159 0.02835" rpy="0.5235987755982988 0 0"/>
      <geometry><box size="0.0175 0.007 0.0235"/></geometry>
    </collision>
    <collision name="rubber_tip">
      <origin xyz="0 0.00758 0.04525" rpy="0 0 0"/>
      <geometry><box size="0.0175 0.0152 0.0185"/></geometry>
    </collision>
  </link>

  <joint name="panda_joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.1750" effort="87"/>
    <safety_controller k_position="100" k_velocity="40" soft_lower_limit="-2.8973" soft_upper_limit="2.8973"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="panda_joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.1750" effort="87"/>
    <safety_controller k_position="100" k_velocity="40" soft_lower_limit="-1.7628" soft_upper_limit="1.7628"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="panda_joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.1750" effort="87"/>
    <safety_controller k_position="100" k_velocity="40" soft_lower_limit="-2.8973" soft_upper_limit="2.8973"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="panda_joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.1750" effort="87"/>
    <safety_controller k_position="100" k_velocity="40" soft_lower_limit="-3.0718" soft_upper_limit="-0.0698"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="panda_joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.6100" effort="12"/>
    <safety_controller k_position="100" k_velocity="40" soft_lower_limit="-2.8973" soft_upper_limit="2.8973"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="panda_joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.6100" effort="12"/>
    <safety_controller k_position="100" k_velocity="40" soft_lower_limit="-0.0175" soft_upper_limit="3.7525"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="panda_joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.6100" effort="12"/>
    <safety_controller k_position="100" k_velocity="40" soft_lower_limit="-2.8973" soft_upper_limit="2.8973"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="panda_joint8" type="fixed">
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
  </joint>
  <joint name="panda_hand_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
    <parent link="panda_link8"/>
    <child link="panda_hand"/>
  </joint>
  <joint name="panda_hand_tcp_joint" type="fixed">
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
    <parent link="panda_hand"/>
    <child link="panda_hand_tcp"/>
  </joint>
  <joint name="panda_finger_joint1" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <parent link="panda_hand"/>
    <child link="panda_leftfinger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" velocity="0.2" effort="100"/>
    <dynamics damping="0.3" friction="0.0"/>
  </joint>
  <joint name="panda_finger_joint2" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0 0 3.141592653589793"/>
    <parent link="panda_hand"/>
    <child link="panda_rightfinger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" velocity="0.2" effort="100"/>
    <mimic joint="panda_finger_joint1" multiplier="1" offset="0"/>
    <dynamics damping="0.3" friction="0.0"/>
  </joint>
</robot>
