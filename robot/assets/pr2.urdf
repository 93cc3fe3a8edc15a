<?xml version="1.0"?>
<!--
  lfd's PR2 description.

  Kinematics (joint names, frames, origins, axes, types and limits) are those of the
  Willow Garage PR2 model, pr2_description (BSD license), for the base, torso, head
  (to head_plate_frame and high_def_optical_frame) and both 7-DoF arms with their
  grippers down to {r,l}_gripper_tool_frame.  Everything else is lfd's own: every
  visual and collision shape is a primitive (box, cylinder, sphere) sized to roughly
  match the robot, masses are round plausible figures, and inertias are diagonal
  tensors computed from those primitives about their centre of mass.  No meshes.

  Left out of the reference: casters and wheels (the base is meant to be loaded with a
  fixed base), base and tilting lasers, stereo/forearm cameras, IMU, motor-screw and
  parallel-linkage joints, <mimic>, <transmission> and <gazebo> tags.
  Added: a Kinect-like RGB camera on the head (head_mount_kinect_rgb_link and its
  optical frame).

  Grippers: PyBullet ignores <mimic>, so command the four finger joints of a gripper
  ({r,l}_gripper_{l,r}_finger_joint and {r,l}_gripper_{l,r}_finger_tip_joint) to the
  SAME angle a (0 closed .. 0.548 open; the axes already carry the signs).  Opening
  width between the pads of this model: w(a) = 2 (0.091504 sin(a + 0.054122) - 0.0045),
  i.e. 0.9 mm at a = 0, 0.08 m at a = 0.454, 0.0947 m at a = 0.548.
-->

<robot name="pr2">

  <!-- ================================================================ materials -->
  <material name="White"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="LightGrey"><color rgba="0.7 0.7 0.7 1"/></material>
  <material name="DarkGrey"><color rgba="0.35 0.35 0.37 1"/></material>
  <material name="Black"><color rgba="0.08 0.08 0.08 1"/></material>

  <!-- ================================================================ base, torso, head -->

  <!-- ground frame under base_link (root) -->
  <link name="base_footprint">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="4e-08" ixy="0" ixz="0" iyy="4e-08" iyz="0" izz="4e-08"/>
    </inertial>
  </link>

  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.051" rpy="0 0 0"/>
  </joint>
  <!-- mobile base (fixed here: no casters, wheels or base laser) -->
  <link name="base_link">
    <inertial>
      <origin xyz="-0.030923 0 0.13154" rpy="0 0 0"/>
      <mass value="100"/>
      <inertia ixx="5.323" ixy="0" ixz="0" iyy="5.989" iyz="0" izz="7.631"/>
    </inertial>
    <!-- base body, 1 cm above the floor -->
    <visual><origin xyz="0 0 0.095" rpy="0 0 0"/><geometry><box size="0.668 0.668 0.27"/></geometry><material name="White"/></visual>
    <collision><origin xyz="0 0 0.095" rpy="0 0 0"/><geometry><box size="0.668 0.668 0.27"/></geometry></collision>
    <!-- rear spine -->
    <visual><origin xyz="-0.2945 0 0.443" rpy="0 0 0"/><geometry><box size="0.079 0.42 0.426"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="-0.2945 0 0.443" rpy="0 0 0"/><geometry><box size="0.079 0.42 0.426"/></geometry></collision>
    <!-- bellows (visual only) -->
    <visual><origin xyz="-0.29 0 0.8" rpy="0 0 0"/><geometry><box size="0.05 0.37 0.3"/></geometry><material name="Black"/></visual>
  </link>

  <joint name="torso_lift_joint" type="prismatic">
    <parent link="base_link"/>
    <child link="torso_lift_link"/>
    <origin xyz="-0.05 0 0.739675" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10000" lower="0.0" upper="0.33" velocity="0.013"/>
  </joint>
  <!-- torso: frame at the shoulder height, centred between the shoulders -->
  <link name="torso_lift_link">
    <inertial>
      <origin xyz="-0.116053 0 0.041325" rpy="0 0 0"/>
      <mass value="35"/>
      <inertia ixx="2.648" ixy="0" ixz="0" iyy="2.487" iyz="0" izz="0.929"/>
    </inertial>
    <!-- lift column (narrow enough for the shoulder-lift hubs to swing past) -->
    <visual><origin xyz="-0.115 0 -0.275" rpy="0 0 0"/><geometry><box size="0.195 0.2 0.46"/></geometry><material name="DarkGrey"/></visual>
    <collision><origin xyz="-0.115 0 -0.275" rpy="0 0 0"/><geometry><box size="0.195 0.2 0.46"/></geometry></collision>
    <!-- back plate -->
    <visual><origin xyz="-0.25 0 0.0565" rpy="0 0 0"/><geometry><box size="0.075 0.416 0.203"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="-0.25 0 0.0565" rpy="0 0 0"/><geometry><box size="0.075 0.416 0.203"/></geometry></collision>
    <!-- shoulder cover -->
    <visual><origin xyz="-0.088 0 0.23" rpy="0 0 0"/><geometry><box size="0.4 0.528 0.14"/></geometry><material name="White"/></visual>
    <collision><origin xyz="-0.088 0 0.23" rpy="0 0 0"/><geometry><box size="0.4 0.528 0.14"/></geometry></collision>
  </link>

  <joint name="head_pan_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="head_pan_link"/>
    <origin xyz="-0.01707 0.0 0.38145" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="2.645" lower="-3.007" upper="3.007" velocity="6"/>
  </joint>
  <!-- head pan yoke -->
  <link name="head_pan_link">
    <inertial>
      <origin xyz="0.022923 0 -0.042577" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.05329" ixy="0" ixz="0" iyy="0.02862" iyz="0" izz="0.07668"/>
    </inertial>
    <!-- turntable -->
    <visual><origin xyz="0.0175 0 -0.048" rpy="0 0 0"/><geometry><box size="0.255 0.32 0.036"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.0175 0 -0.048" rpy="0 0 0"/><geometry><box size="0.255 0.32 0.036"/></geometry></collision>
    <!-- yoke arm -->
    <visual><origin xyz="0.07 0.155 0.0045" rpy="0 0 0"/><geometry><box size="0.1 0.012 0.141"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.07 0.155 0.0045" rpy="0 0 0"/><geometry><box size="0.1 0.012 0.141"/></geometry></collision>
    <!-- yoke arm -->
    <visual><origin xyz="0.07 -0.155 0.0045" rpy="0 0 0"/><geometry><box size="0.1 0.012 0.141"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.07 -0.155 0.0045" rpy="0 0 0"/><geometry><box size="0.1 0.012 0.141"/></geometry></collision>
  </link>

  <joint name="head_tilt_joint" type="revolute">
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <origin xyz="0.068 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="18" lower="-0.471238" upper="1.39626" velocity="5"/>
  </joint>
  <!-- sensor head; the PR2 stereo and high-def cameras look out of its front face -->
  <link name="head_tilt_link">
    <inertial>
      <origin xyz="-0.0585 0 0.1005" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.03277" ixy="0" ixz="0" iyy="0.02463" iyz="0" izz="0.04948"/>
    </inertial>
    <!-- sensor head; front face at x=0.066, just behind the camera frames -->
    <visual><origin xyz="-0.0585 0 0.1005" rpy="0 0 0"/><geometry><box size="0.249 0.294 0.109"/></geometry><material name="DarkGrey"/></visual>
    <collision><origin xyz="-0.0585 0 0.1005" rpy="0 0 0"/><geometry><box size="0.249 0.294 0.109"/></geometry></collision>
  </link>

  <joint name="head_plate_frame_joint" type="fixed">
    <parent link="head_tilt_link"/>
    <child link="head_plate_frame"/>
    <origin xyz="0.0232 0 0.0645" rpy="0 0 0"/>
  </joint>
  <link name="head_plate_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="4e-08" ixy="0" ixz="0" iyy="4e-08" iyz="0" izz="4e-08"/>
    </inertial>
  </link>

  <joint name="sensor_mount_frame_joint" type="fixed">
    <parent link="head_plate_frame"/>
    <child link="sensor_mount_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="sensor_mount_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="4e-08" ixy="0" ixz="0" iyy="4e-08" iyz="0" izz="4e-08"/>
    </inertial>
  </link>

  <joint name="high_def_frame_joint" type="fixed">
    <parent link="sensor_mount_link"/>
    <child link="high_def_frame"/>
    <origin xyz="0.046457 -0.110 0.054600" rpy="0 0 0"/>
  </joint>
  <link name="high_def_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="4e-08" ixy="0" ixz="0" iyy="4e-08" iyz="0" izz="4e-08"/>
    </inertial>
  </link>

  <joint name="high_def_optical_frame_joint" type="fixed">
    <parent link="high_def_frame"/>
    <child link="high_def_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.57079632679 0.0 -1.57079632679"/>
  </joint>
  <link name="high_def_optical_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="4e-08" ixy="0" ixz="0" iyy="4e-08" iyz="0" izz="4e-08"/>
    </inertial>
  </link>

  <!-- lfd addition: RGB-D sensor 13 cm above the head plate (head top is at +0.0905) -->
  <joint name="head_mount_kinect_rgb_joint" type="fixed">
    <parent link="head_plate_frame"/>
    <child link="head_mount_kinect_rgb_link"/>
    <origin xyz="-0.01 0 0.13" rpy="0 0 0"/>
  </joint>
  <!-- Kinect-like RGB camera: x forward, y left, z up -->
  <link name="head_mount_kinect_rgb_link">
    <inertial>
      <origin xyz="-0.033 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.002661" ixy="0" ixz="0" iyy="0.0001847" iyz="0" izz="0.00275"/>
    </inertial>
    <!-- sensor bar, entirely behind the lens (x < 0) -->
    <visual><origin xyz="-0.033 0 0" rpy="0 0 0"/><geometry><box size="0.064 0.28 0.038"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="-0.033 0 0" rpy="0 0 0"/><geometry><box size="0.064 0.28 0.038"/></geometry></collision>
    <!-- mount post down to the head top (visual only) -->
    <visual><origin xyz="-0.033 0 -0.02925" rpy="0 0 0"/><geometry><box size="0.03 0.05 0.0205"/></geometry><material name="DarkGrey"/></visual>
  </link>

  <joint name="head_mount_kinect_rgb_optical_frame_joint" type="fixed">
    <parent link="head_mount_kinect_rgb_link"/>
    <child link="head_mount_kinect_rgb_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.57079632679 0 -1.57079632679"/>
  </joint>
  <!-- optical convention: z forward, x right, y down -->
  <link name="head_mount_kinect_rgb_optical_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="4e-08" ixy="0" ixz="0" iyy="4e-08" iyz="0" izz="4e-08"/>
    </inertial>
  </link>

  <!-- ================================================================ right arm -->

  <joint name="r_shoulder_pan_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="r_shoulder_pan_link"/>
    <origin xyz="0.0 -0.188 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" lower="-2.2853981634" upper="0.714601836603" velocity="2.088"/>
  </joint>
  <link name="r_shoulder_pan_link">
    <inertial>
      <origin xyz="-0.044176 0 -0.15664" rpy="0 0 0"/>
      <mass value="12"/>
      <inertia ixx="0.4292" ixy="0" ixz="0" iyy="0.4142" iyz="0" izz="0.07072"/>
    </inertial>
    <!-- shoulder cap -->
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.11" length="0.08"/></geometry><material name="White"/></visual>
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.11" length="0.08"/></geometry></collision>
    <!-- counterbalance housing, behind the lift axis -->
    <visual><origin xyz="-0.0525 0 -0.205" rpy="0 0 0"/><geometry><box size="0.145 0.21 0.53"/></geometry><material name="White"/></visual>
    <collision><origin xyz="-0.0525 0 -0.205" rpy="0 0 0"/><geometry><box size="0.145 0.21 0.53"/></geometry></collision>
  </link>

  <joint name="r_shoulder_lift_joint" type="revolute">
    <parent link="r_shoulder_pan_link"/>
    <child link="r_shoulder_lift_link"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="30" lower="-0.5236" upper="1.3963" velocity="2.082"/>
  </joint>
  <link name="r_shoulder_lift_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.01369" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.01369"/>
    </inertial>
    <!-- lift hub -->
    <visual><origin xyz="0 0 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.12" length="0.15"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.12" length="0.15"/></geometry></collision>
  </link>

  <joint name="r_upper_arm_roll_joint" type="revolute">
    <parent link="r_shoulder_lift_link"/>
    <child link="r_upper_arm_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="30" lower="-3.9" upper="0.8" velocity="3.27"/>
  </joint>
  <link name="r_upper_arm_roll_link">
    <inertial>
      <origin xyz="0.1295 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0002592" ixy="0" ixz="0" iyy="0.0001333" iyz="0" izz="0.0001333"/>
    </inertial>
    <!-- roll collar -->
    <visual><origin xyz="0.1295 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.072" length="0.021"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0.1295 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.072" length="0.021"/></geometry></collision>
  </link>

  <joint name="r_upper_arm_joint" type="fixed">
    <parent link="r_upper_arm_roll_link"/>
    <child link="r_upper_arm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="r_upper_arm_link">
    <inertial>
      <origin xyz="0.261739 0 0" rpy="0 0 0"/>
      <mass value="6"/>
      <inertia ixx="0.0175" ixy="0" ixz="0" iyy="0.06039" iyz="0" izz="0.06545"/>
    </inertial>
    <!-- upper arm body -->
    <visual><origin xyz="0.2 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.065" length="0.12"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.2 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.065" length="0.12"/></geometry></collision>
    <!-- side rail (low, so the folded forearm clears it) -->
    <visual><origin xyz="0.29 0.058 0" rpy="0 0 0"/><geometry><box size="0.08 0.02 0.06"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.29 0.058 0" rpy="0 0 0"/><geometry><box size="0.08 0.02 0.06"/></geometry></collision>
    <!-- side rail -->
    <visual><origin xyz="0.29 -0.058 0" rpy="0 0 0"/><geometry><box size="0.08 0.02 0.06"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.29 -0.058 0" rpy="0 0 0"/><geometry><box size="0.08 0.02 0.06"/></geometry></collision>
    <!-- elbow clevis -->
    <visual><origin xyz="0.4 0.058 0" rpy="0 0 0"/><geometry><box size="0.14 0.02 0.12"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.4 0.058 0" rpy="0 0 0"/><geometry><box size="0.14 0.02 0.12"/></geometry></collision>
    <!-- elbow clevis -->
    <visual><origin xyz="0.4 -0.058 0" rpy="0 0 0"/><geometry><box size="0.14 0.02 0.12"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.4 -0.058 0" rpy="0 0 0"/><geometry><box size="0.14 0.02 0.12"/></geometry></collision>
  </link>

  <joint name="r_elbow_flex_joint" type="revolute">
    <parent link="r_upper_arm_link"/>
    <child link="r_elbow_flex_link"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="30" lower="-2.3213" upper="0.00" velocity="3.3"/>
  </joint>
  <link name="r_elbow_flex_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.002689" ixy="0" ixz="0" iyy="0.003169" iyz="0" izz="0.002689"/>
    </inertial>
    <!-- elbow hub -->
    <visual><origin xyz="0 0 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.065" length="0.094"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.065" length="0.094"/></geometry></collision>
  </link>

  <joint name="r_forearm_roll_joint" type="continuous">
    <parent link="r_elbow_flex_link"/>
    <child link="r_forearm_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="30" velocity="3.6"/>
  </joint>
  <link name="r_forearm_roll_link">
    <inertial>
      <origin xyz="0.0375 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002522" ixy="0" ixz="0" iyy="0.0004567" iyz="0" izz="0.0004567"/>
    </inertial>
    <!-- forearm roll -->
    <visual><origin xyz="0.0375 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.041" length="0.115"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0.0375 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.041" length="0.115"/></geometry></collision>
  </link>

  <joint name="r_forearm_joint" type="fixed">
    <parent link="r_forearm_roll_link"/>
    <child link="r_forearm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="r_forearm_link">
    <inertial>
      <origin xyz="0.170755 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.003666" ixy="0" ixz="0" iyy="0.006797" iyz="0" izz="0.006797"/>
    </inertial>
    <!-- forearm -->
    <visual><origin xyz="0.1675 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.055" length="0.145"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.1675 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.055" length="0.145"/></geometry></collision>
    <!-- wrist neck (thin, so the flexed palm clears the forearm) -->
    <visual><origin xyz="0.26 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.02" length="0.04"/></geometry><material name="DarkGrey"/></visual>
    <collision><origin xyz="0.26 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.02" length="0.04"/></geometry></collision>
  </link>

  <joint name="r_wrist_flex_joint" type="revolute">
    <parent link="r_forearm_link"/>
    <child link="r_wrist_flex_link"/>
    <origin xyz="0.321 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="10" lower="-2.18" upper="0.0" velocity="3.078"/>
  </joint>
  <link name="r_wrist_flex_link">
    <inertial>
      <origin xyz="-0.005 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000327" ixy="0" ixz="0" iyy="0.0004242" iyz="0" izz="0.0002442"/>
    </inertial>
    <!-- wrist flex block -->
    <visual><origin xyz="-0.005 0 0" rpy="0 0 0"/><geometry><box size="0.064 0.042 0.078"/></geometry><material name="DarkGrey"/></visual>
    <collision><origin xyz="-0.005 0 0" rpy="0 0 0"/><geometry><box size="0.064 0.042 0.078"/></geometry></collision>
  </link>

  <joint name="r_wrist_roll_joint" type="continuous">
    <parent link="r_wrist_flex_link"/>
    <child link="r_wrist_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="10" velocity="3.6"/>
  </joint>
  <link name="r_wrist_roll_link">
    <inertial>
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.42e-05" ixy="0" ixz="0" iyy="1.373e-05" iyz="0" izz="1.373e-05"/>
    </inertial>
    <!-- wrist roll -->
    <visual><origin xyz="0.035 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.022" length="0.014"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0.035 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.022" length="0.014"/></geometry></collision>
  </link>

  <joint name="r_gripper_palm_joint" type="fixed">
    <parent link="r_wrist_roll_link"/>
    <child link="r_gripper_palm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <!-- palm; the fingers pivot inside it -->
  <link name="r_gripper_palm_link">
    <inertial>
      <origin xyz="0.088177 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0007298" ixy="0" ixz="0" iyy="0.0005518" iyz="0" izz="0.0009842"/>
    </inertial>
    <!-- palm neck -->
    <visual><origin xyz="0.055 0 0" rpy="0 0 0"/><geometry><box size="0.026 0.06 0.044"/></geometry><material name="DarkGrey"/></visual>
    <collision><origin xyz="0.055 0 0" rpy="0 0 0"/><geometry><box size="0.026 0.06 0.044"/></geometry></collision>
    <!-- palm -->
    <visual><origin xyz="0.0965 0 0" rpy="0 0 0"/><geometry><box size="0.057 0.1 0.048"/></geometry><material name="DarkGrey"/></visual>
    <collision><origin xyz="0.0965 0 0" rpy="0 0 0"/><geometry><box size="0.057 0.1 0.048"/></geometry></collision>
  </link>

  <joint name="r_gripper_tool_joint" type="fixed">
    <parent link="r_gripper_palm_link"/>
    <child link="r_gripper_tool_frame"/>
    <origin xyz="0.18 0 0" rpy="0 0 0"/>
  </joint>
  <!-- between the fingertip pads -->
  <link name="r_gripper_tool_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="4e-08" ixy="0" ixz="0" iyy="4e-08" iyz="0" izz="4e-08"/>
    </inertial>
  </link>

  <!-- opens with +angle; reference mimics r_finger and both tips on this joint (x1) -->
  <joint name="r_gripper_l_finger_joint" type="revolute">
    <parent link="r_gripper_palm_link"/>
    <child link="r_gripper_l_finger_link"/>
    <origin xyz="0.07691 0.01 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000.0" lower="0.0" upper="0.548" velocity="0.5"/>
  </joint>
  <link name="r_gripper_l_finger_link">
    <inertial>
      <origin xyz="0.045 0.012 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="9.633e-06" ixy="0" ixz="0" iyy="6.083e-05" iyz="0" izz="5.547e-05"/>
    </inertial>
    <!-- proximal finger -->
    <visual><origin xyz="0.045 0.012 0" rpy="0 0 0"/><geometry><box size="0.08 0.016 0.03"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.045 0.012 0" rpy="0 0 0"/><geometry><box size="0.08 0.016 0.03"/></geometry></collision>
  </link>

  <!-- opens with +angle (axis -z); command = l_finger_joint -->
  <joint name="r_gripper_r_finger_joint" type="revolute">
    <parent link="r_gripper_palm_link"/>
    <child link="r_gripper_r_finger_link"/>
    <origin xyz="0.07691 -0.01 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="1000.0" lower="0.0" upper="0.548" velocity="0.5"/>
  </joint>
  <link name="r_gripper_r_finger_link">
    <inertial>
      <origin xyz="0.045 -0.012 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="9.633e-06" ixy="0" ixz="0" iyy="6.083e-05" iyz="0" izz="5.547e-05"/>
    </inertial>
    <!-- proximal finger -->
    <visual><origin xyz="0.045 -0.012 0" rpy="0 0 0"/><geometry><box size="0.08 0.016 0.03"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.045 -0.012 0" rpy="0 0 0"/><geometry><box size="0.08 0.016 0.03"/></geometry></collision>
  </link>

  <!-- command = l_finger_joint (same sign) to keep the pad parallel -->
  <joint name="r_gripper_l_finger_tip_joint" type="revolute">
    <parent link="r_gripper_l_finger_link"/>
    <child link="r_gripper_l_finger_tip_link"/>
    <origin xyz="0.09137 0.00495 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="1000.0" lower="0.0" upper="0.548" velocity="0.5"/>
  </joint>
  <link name="r_gripper_l_finger_tip_link">
    <inertial>
      <origin xyz="0.009 -0.00725 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.893e-06" ixy="0" ixz="0" iyy="9.367e-06" iyz="0" izz="8.226e-06"/>
    </inertial>
    <!-- tip pad; inner face 0.45 mm off the palm mid-plane when closed -->
    <visual><origin xyz="0.009 -0.00725 0" rpy="0 0 0"/><geometry><box size="0.042 0.0145 0.022"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0.009 -0.00725 0" rpy="0 0 0"/><geometry><box size="0.042 0.0145 0.022"/></geometry></collision>
  </link>

  <!-- command = l_finger_joint (same sign) to keep the pad parallel -->
  <joint name="r_gripper_r_finger_tip_joint" type="revolute">
    <parent link="r_gripper_r_finger_link"/>
    <child link="r_gripper_r_finger_tip_link"/>
    <origin xyz="0.09137 -0.00495 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000.0" lower="0.0" upper="0.548" velocity="0.5"/>
  </joint>
  <link name="r_gripper_r_finger_tip_link">
    <inertial>
      <origin xyz="0.009 0.00725 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.893e-06" ixy="0" ixz="0" iyy="9.367e-06" iyz="0" izz="8.226e-06"/>
    </inertial>
    <!-- tip pad; inner face 0.45 mm off the palm mid-plane when closed -->
    <visual><origin xyz="0.009 0.00725 0" rpy="0 0 0"/><geometry><box size="0.042 0.0145 0.022"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0.009 0.00725 0" rpy="0 0 0"/><geometry><box size="0.042 0.0145 0.022"/></geometry></collision>
  </link>

  <!-- ================================================================ left arm -->

  <joint name="l_shoulder_pan_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="l_shoulder_pan_link"/>
    <origin xyz="0.0 0.188 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" lower="-0.714601836603" upper="2.2853981634" velocity="2.088"/>
  </joint>
  <link name="l_shoulder_pan_link">
    <inertial>
      <origin xyz="-0.044176 0 -0.15664" rpy="0 0 0"/>
      <mass value="12"/>
      <inertia ixx="0.4292" ixy="0" ixz="0" iyy="0.4142" iyz="0" izz="0.07072"/>
    </inertial>
    <!-- shoulder cap -->
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.11" length="0.08"/></geometry><material name="White"/></visual>
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.11" length="0.08"/></geometry></collision>
    <!-- counterbalance housing, behind the lift axis -->
    <visual><origin xyz="-0.0525 0 -0.205" rpy="0 0 0"/><geometry><box size="0.145 0.21 0.53"/></geometry><material name="White"/></visual>
    <collision><origin xyz="-0.0525 0 -0.205" rpy="0 0 0"/><geometry><box size="0.145 0.21 0.53"/></geometry></collision>
  </link>

  <joint name="l_shoulder_lift_joint" type="revolute">
    <parent link="l_shoulder_pan_link"/>
    <child link="l_shoulder_lift_link"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="30" lower="-0.5236" upper="1.3963" velocity="2.082"/>
  </joint>
  <link name="l_shoulder_lift_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.01369" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.01369"/>
    </inertial>
    <!-- lift hub -->
    <visual><origin xyz="0 0 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.12" length="0.15"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.12" length="0.15"/></geometry></collision>
  </link>

  <joint name="l_upper_arm_roll_joint" type="revolute">
    <parent link="l_shoulder_lift_link"/>
    <child link="l_upper_arm_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="30" lower="-0.8" upper="3.9" velocity="3.27"/>
  </joint>
  <link name="l_upper_arm_roll_link">
    <inertial>
      <origin xyz="0.1295 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0002592" ixy="0" ixz="0" iyy="0.0001333" iyz="0" izz="0.0001333"/>
    </inertial>
    <!-- roll collar -->
    <visual><origin xyz="0.1295 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.072" length="0.021"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0.1295 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.072" length="0.021"/></geometry></collision>
  </link>

  <joint name="l_upper_arm_joint" type="fixed">
    <parent link="l_upper_arm_roll_link"/>
    <child link="l_upper_arm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="l_upper_arm_link">
    <inertial>
      <origin xyz="0.261739 0 0" rpy="0 0 0"/>
      <mass value="6"/>
      <inertia ixx="0.0175" ixy="0" ixz="0" iyy="0.06039" iyz="0" izz="0.06545"/>
    </inertial>
    <!-- upper arm body -->
    <visual><origin xyz="0.2 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.065" length="0.12"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.2 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.065" length="0.12"/></geometry></collision>
    <!-- side rail (low, so the folded forearm clears it) -->
    <visual><origin xyz="0.29 0.058 0" rpy="0 0 0"/><geometry><box size="0.08 0.02 0.06"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.29 0.058 0" rpy="0 0 0"/><geometry><box size="0.08 0.02 0.06"/></geometry></collision>
    <!-- side rail -->
    <visual><origin xyz="0.29 -0.058 0" rpy="0 0 0"/><geometry><box size="0.08 0.02 0.06"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.29 -0.058 0" rpy="0 0 0"/><geometry><box size="0.08 0.02 0.06"/></geometry></collision>
    <!-- elbow clevis -->
    <visual><origin xyz="0.4 0.058 0" rpy="0 0 0"/><geometry><box size="0.14 0.02 0.12"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.4 0.058 0" rpy="0 0 0"/><geometry><box size="0.14 0.02 0.12"/></geometry></collision>
    <!-- elbow clevis -->
    <visual><origin xyz="0.4 -0.058 0" rpy="0 0 0"/><geometry><box size="0.14 0.02 0.12"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.4 -0.058 0" rpy="0 0 0"/><geometry><box size="0.14 0.02 0.12"/></geometry></collision>
  </link>

  <joint name="l_elbow_flex_joint" type="revolute">
    <parent link="l_upper_arm_link"/>
    <child link="l_elbow_flex_link"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="30" lower="-2.3213" upper="0.00" velocity="3.3"/>
  </joint>
  <link name="l_elbow_flex_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.002689" ixy="0" ixz="0" iyy="0.003169" iyz="0" izz="0.002689"/>
    </inertial>
    <!-- elbow hub -->
    <visual><origin xyz="0 0 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.065" length="0.094"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.065" length="0.094"/></geometry></collision>
  </link>

  <joint name="l_forearm_roll_joint" type="continuous">
    <parent link="l_elbow_flex_link"/>
    <child link="l_forearm_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="30" velocity="3.6"/>
  </joint>
  <link name="l_forearm_roll_link">
    <inertial>
      <origin xyz="0.0375 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002522" ixy="0" ixz="0" iyy="0.0004567" iyz="0" izz="0.0004567"/>
    </inertial>
    <!-- forearm roll -->
    <visual><origin xyz="0.0375 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.041" length="0.115"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0.0375 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.041" length="0.115"/></geometry></collision>
  </link>

  <joint name="l_forearm_joint" type="fixed">
    <parent link="l_forearm_roll_link"/>
    <child link="l_forearm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="l_forearm_link">
    <inertial>
      <origin xyz="0.170755 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.003666" ixy="0" ixz="0" iyy="0.006797" iyz="0" izz="0.006797"/>
    </inertial>
    <!-- forearm -->
    <visual><origin xyz="0.1675 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.055" length="0.145"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.1675 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.055" length="0.145"/></geometry></collision>
    <!-- wrist neck (thin, so the flexed palm clears the forearm) -->
    <visual><origin xyz="0.26 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.02" length="0.04"/></geometry><material name="DarkGrey"/></visual>
    <collision><origin xyz="0.26 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.02" length="0.04"/></geometry></collision>
  </link>

  <joint name="l_wrist_flex_joint" type="revolute">
    <parent link="l_forearm_link"/>
    <child link="l_wrist_flex_link"/>
    <origin xyz="0.321 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="10" lower="-2.18" upper="0.0" velocity="3.078"/>
  </joint>
  <link name="l_wrist_flex_link">
    <inertial>
      <origin xyz="-0.005 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000327" ixy="0" ixz="0" iyy="0.0004242" iyz="0" izz="0.0002442"/>
    </inertial>
    <!-- wrist flex block -->
    <visual><origin xyz="-0.005 0 0" rpy="0 0 0"/><geometry><box size="0.064 0.042 0.078"/></geometry><material name="DarkGrey"/></visual>
    <collision><origin xyz="-0.005 0 0" rpy="0 0 0"/><geometry><box size="0.064 0.042 0.078"/></geometry></collision>
  </link>

  <joint name="l_wrist_roll_joint" type="continuous">
    <parent link="l_wrist_flex_link"/>
    <child link="l_wrist_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="10" velocity="3.6"/>
  </joint>
  <link name="l_wrist_roll_link">
    <inertial>
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.42e-05" ixy="0" ixz="0" iyy="1.373e-05" iyz="0" izz="1.373e-05"/>
    </inertial>
    <!-- wrist roll -->
    <visual><origin xyz="0.035 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.022" length="0.014"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0.035 0 0" rpy="0 1.570796 0"/><geometry><cylinder radius="0.022" length="0.014"/></geometry></collision>
  </link>

  <joint name="l_gripper_palm_joint" type="fixed">
    <parent link="l_wrist_roll_link"/>
    <child link="l_gripper_palm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <!-- palm; the fingers pivot inside it -->
  <link name="l_gripper_palm_link">
    <inertial>
      <origin xyz="0.088177 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0007298" ixy="0" ixz="0" iyy="0.0005518" iyz="0" izz="0.0009842"/>
    </inertial>
    <!-- palm neck -->
    <visual><origin xyz="0.055 0 0" rpy="0 0 0"/><geometry><box size="0.026 0.06 0.044"/></geometry><material name="DarkGrey"/></visual>
    <collision><origin xyz="0.055 0 0" rpy="0 0 0"/><geometry><box size="0.026 0.06 0.044"/></geometry></collision>
    <!-- palm -->
    <visual><origin xyz="0.0965 0 0" rpy="0 0 0"/><geometry><box size="0.057 0.1 0.048"/></geometry><material name="DarkGrey"/></visual>
    <collision><origin xyz="0.0965 0 0" rpy="0 0 0"/><geometry><box size="0.057 0.1 0.048"/></geometry></collision>
  </link>

  <joint name="l_gripper_tool_joint" type="fixed">
    <parent link="l_gripper_palm_link"/>
    <child link="l_gripper_tool_frame"/>
    <origin xyz="0.18 0 0" rpy="0 0 0"/>
  </joint>
  <!-- between the fingertip pads -->
  <link name="l_gripper_tool_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="4e-08" ixy="0" ixz="0" iyy="4e-08" iyz="0" izz="4e-08"/>
    </inertial>
  </link>

  <!-- opens with +angle; reference mimics r_finger and both tips on this joint (x1) -->
  <joint name="l_gripper_l_finger_joint" type="revolute">
    <parent link="l_gripper_palm_link"/>
    <child link="l_gripper_l_finger_link"/>
    <origin xyz="0.07691 0.01 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000.0" lower="0.0" upper="0.548" velocity="0.5"/>
  </joint>
  <link name="l_gripper_l_finger_link">
    <inertial>
      <origin xyz="0.045 0.012 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="9.633e-06" ixy="0" ixz="0" iyy="6.083e-05" iyz="0" izz="5.547e-05"/>
    </inertial>
    <!-- proximal finger -->
    <visual><origin xyz="0.045 0.012 0" rpy="0 0 0"/><geometry><box size="0.08 0.016 0.03"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.045 0.012 0" rpy="0 0 0"/><geometry><box size="0.08 0.016 0.03"/></geometry></collision>
  </link>

  <!-- opens with +angle (axis -z); command = l_finger_joint -->
  <joint name="l_gripper_r_finger_joint" type="revolute">
    <parent link="l_gripper_palm_link"/>
    <child link="l_gripper_r_finger_link"/>
    <origin xyz="0.07691 -0.01 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="1000.0" lower="0.0" upper="0.548" velocity="0.5"/>
  </joint>
  <link name="l_gripper_r_finger_link">
    <inertial>
      <origin xyz="0.045 -0.012 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="9.633e-06" ixy="0" ixz="0" iyy="6.083e-05" iyz="0" izz="5.547e-05"/>
    </inertial>
    <!-- proximal finger -->
    <visual><origin xyz="0.045 -0.012 0" rpy="0 0 0"/><geometry><box size="0.08 0.016 0.03"/></geometry><material name="LightGrey"/></visual>
    <collision><origin xyz="0.045 -0.012 0" rpy="0 0 0"/><geometry><box size="0.08 0.016 0.03"/></geometry></collision>
  </link>

  <!-- command = l_finger_joint (same sign) to keep the pad parallel -->
  <joint name="l_gripper_l_finger_tip_joint" type="revolute">
    <parent link="l_gripper_l_finger_link"/>
    <child link="l_gripper_l_finger_tip_link"/>
    <origin xyz="0.09137 0.00495 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="1000.0" lower="0.0" upper="0.548" velocity="0.5"/>
  </joint>
  <link name="l_gripper_l_finger_tip_link">
    <inertial>
      <origin xyz="0.009 -0.00725 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.893e-06" ixy="0" ixz="0" iyy="9.367e-06" iyz="0" izz="8.226e-06"/>
    </inertial>
    <!-- tip pad; inner face 0.45 mm off the palm mid-plane when closed -->
    <visual><origin xyz="0.009 -0.00725 0" rpy="0 0 0"/><geometry><box size="0.042 0.0145 0.022"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0.009 -0.00725 0" rpy="0 0 0"/><geometry><box size="0.042 0.0145 0.022"/></geometry></collision>
  </link>

  <!-- command = l_finger_joint (same sign) to keep the pad parallel -->
  <joint name="l_gripper_r_finger_tip_joint" type="revolute">
    <parent link="l_gripper_r_finger_link"/>
    <child link="l_gripper_r_finger_tip_link"/>
    <origin xyz="0.09137 -0.00495 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000.0" lower="0.0" upper="0.548" velocity="0.5"/>
  </joint>
  <link name="l_gripper_r_finger_tip_link">
    <inertial>
      <origin xyz="0.009 0.00725 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.893e-06" ixy="0" ixz="0" iyy="9.367e-06" iyz="0" izz="8.226e-06"/>
    </inertial>
    <!-- tip pad; inner face 0.45 mm off the palm mid-plane when closed -->
    <visual><origin xyz="0.009 0.00725 0" rpy="0 0 0"/><geometry><box size="0.042 0.0145 0.022"/></geometry><material name="Black"/></visual>
    <collision><origin xyz="0.009 0.00725 0" rpy="0 0 0"/><geometry><box size="0.042 0.0145 0.022"/></geometry></collision>
  </link>

</robot>
