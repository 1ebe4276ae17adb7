<?xml version="1.0"?>
<!-- CB humanoid (Hyon, Hale & Cheng, IEEE T-RO 2007). Written by
     tools/model/author_cb.py; see docs/model.md for sources. -->
<robot name="cb">
  <link name="pelvis">
    <inertial>
      <origin xyz="0.0 0.0 0.03" rpy="0 0 0"/>
      <mass value="10.46629"/>
      <inertia ixx="0.100825260333" ixy="0" ixz="0" iyy="0.064542121667" iyz="0" izz="0.120711211333"/>
    </inertial>
    <visual name="pelvis_sphere_0">
      <origin xyz="0.0 0.0 0.05" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.125938571666"/></geometry>
      <material name="trunk"><color rgba="0.55 0.6 0.7 1.0"/></material>
    </visual>
  </link>
  <link name="waist_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.000853333333" ixy="0" ixz="0" iyy="0.000853333333" iyz="0" izz="0.000853333333"/>
    </inertial>
    <visual name="waist_1_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="waist_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.000853333333" ixy="0" ixz="0" iyy="0.000853333333" iyz="0" izz="0.000853333333"/>
    </inertial>
    <visual name="waist_2_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="chest">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0 0 0"/>
      <mass value="28.65573"/>
      <inertia ixx="0.771794328" ixy="0" ixz="0" iyy="0.599859948" iyz="0" izz="0.447029388"/>
    </inertial>
    <visual name="chest_cylinder_0">
      <origin xyz="0.0 0.0 0.22" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.176635217327" length="0.086729565347"/></geometry>
      <material name="trunk"><color rgba="0.55 0.6 0.7 1.0"/></material>
    </visual>
    <visual name="chest_sphere_1">
      <origin xyz="0.0 0.0 0.176635217327" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.176635217327"/></geometry>
      <material name="trunk"><color rgba="0.55 0.6 0.7 1.0"/></material>
    </visual>
    <visual name="chest_sphere_2">
      <origin xyz="0.0 0.0 0.263364782673" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.176635217327"/></geometry>
      <material name="trunk"><color rgba="0.55 0.6 0.7 1.0"/></material>
    </visual>
  </link>
  <link name="neck_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00032"/>
    </inertial>
    <visual name="neck_1_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="neck_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00032"/>
    </inertial>
    <visual name="neck_2_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="head">
    <inertial>
      <origin xyz="0.0 0.0 0.12" rpy="0 0 0"/>
      <mass value="5.90278"/>
      <inertia ixx="0.033736512701" ixy="0" ixz="0" iyy="0.031215071752" iyz="0" izz="0.023161148719"/>
    </inertial>
    <visual name="head_sphere_0">
      <origin xyz="0.0 0.0 0.12" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.111532237492"/></geometry>
      <material name="head"><color rgba="0.8 0.75 0.6 1.0"/></material>
    </visual>
  </link>
  <link name="r_hip_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00064" ixy="0" ixz="0" iyy="0.00064" iyz="0" izz="0.00064"/>
    </inertial>
    <visual name="r_hip_1_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="r_hip_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00064" ixy="0" ixz="0" iyy="0.00064" iyz="0" izz="0.00064"/>
    </inertial>
    <visual name="r_hip_2_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="r_thigh">
    <inertial>
      <origin xyz="0.0 0.0 -0.15561" rpy="0 0 0"/>
      <mass value="12.06792"/>
      <inertia ixx="0.188621594427" ixy="0" ixz="0" iyy="0.188621594427" iyz="0" izz="0.038687632393"/>
    </inertial>
    <visual name="r_thigh_cylinder_0">
      <origin xyz="0.0 0.0 -0.19" rpy="0.0 3.14159265359 0.0"/>
      <geometry><cylinder radius="0.080072771902" length="0.219854456197"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
    <visual name="r_thigh_sphere_1">
      <origin xyz="0.0 0.0 -0.080072771902" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.080072771902"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
    <visual name="r_thigh_sphere_2">
      <origin xyz="0.0 0.0 -0.299927228098" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.080072771902"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
  </link>
  <link name="r_shank">
    <inertial>
      <origin xyz="0.0 0.0 -0.164983" rpy="0 0 0"/>
      <mass value="3.25721"/>
      <inertia ixx="0.02764699295" ixy="0" ixz="0" iyy="0.028995430986" iyz="0" izz="0.004730680928"/>
    </inertial>
    <visual name="r_shank_cylinder_0">
      <origin xyz="0.0 0.0 -0.185" rpy="0.0 3.14159265359 0.0"/>
      <geometry><cylinder radius="0.053895678862" length="0.262208642276"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
    <visual name="r_shank_sphere_1">
      <origin xyz="0.0 0.0 -0.053895678862" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.053895678862"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
    <visual name="r_shank_sphere_2">
      <origin xyz="0.0 0.0 -0.316104321138" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.053895678862"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
  </link>
  <link name="r_ankle_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000426666667" ixy="0" ixz="0" iyy="0.000426666667" iyz="0" izz="0.000426666667"/>
    </inertial>
    <visual name="r_ankle_1_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="r_ankle_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000426666667" ixy="0" ixz="0" iyy="0.000426666667" iyz="0" izz="0.000426666667"/>
    </inertial>
    <visual name="r_ankle_2_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="r_foot">
    <inertial>
      <origin xyz="0.02 0.0 -0.045" rpy="0 0 0"/>
      <mass value="1.28369"/>
      <inertia ixx="0.001925535" ixy="0" ixz="0" iyy="0.00818352375" iyz="0" izz="0.00933884475"/>
    </inertial>
    <visual name="r_foot_box_0">
      <origin xyz="0.0 0.0 -0.06" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.27 0.12 0.02"/></geometry>
      <material name="foot"><color rgba="0.25 0.25 0.3 1.0"/></material>
    </visual>
    <collision name="sole">
      <origin xyz="0.0 0.0 -0.06" rpy="0 0 0"/>
      <geometry><box size="0.27 0.12 0.02"/></geometry>
    </collision>
  </link>
  <link name="l_hip_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00064" ixy="0" ixz="0" iyy="0.00064" iyz="0" izz="0.00064"/>
    </inertial>
    <visual name="l_hip_1_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="l_hip_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00064" ixy="0" ixz="0" iyy="0.00064" iyz="0" izz="0.00064"/>
    </inertial>
    <visual name="l_hip_2_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="l_thigh">
    <inertial>
      <origin xyz="0.0 0.0 -0.15561" rpy="0 0 0"/>
      <mass value="12.06792"/>
      <inertia ixx="0.188621594427" ixy="0" ixz="0" iyy="0.188621594427" iyz="0" izz="0.038687632393"/>
    </inertial>
    <visual name="l_thigh_cylinder_0">
      <origin xyz="0.0 0.0 -0.19" rpy="0.0 3.14159265359 0.0"/>
      <geometry><cylinder radius="0.080072771902" length="0.219854456197"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
    <visual name="l_thigh_sphere_1">
      <origin xyz="0.0 0.0 -0.080072771902" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.080072771902"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
    <visual name="l_thigh_sphere_2">
      <origin xyz="0.0 0.0 -0.299927228098" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.080072771902"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
  </link>
  <link name="l_shank">
    <inertial>
      <origin xyz="0.0 0.0 -0.164983" rpy="0 0 0"/>
      <mass value="3.25721"/>
      <inertia ixx="0.02764699295" ixy="0" ixz="0" iyy="0.028995430986" iyz="0" izz="0.004730680928"/>
    </inertial>
    <visual name="l_shank_cylinder_0">
      <origin xyz="0.0 0.0 -0.185" rpy="0.0 3.14159265359 0.0"/>
      <geometry><cylinder radius="0.053895678862" length="0.262208642276"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
    <visual name="l_shank_sphere_1">
      <origin xyz="0.0 0.0 -0.053895678862" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.053895678862"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
    <visual name="l_shank_sphere_2">
      <origin xyz="0.0 0.0 -0.316104321138" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.053895678862"/></geometry>
      <material name="leg"><color rgba="0.3 0.45 0.7 1.0"/></material>
    </visual>
  </link>
  <link name="l_ankle_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000426666667" ixy="0" ixz="0" iyy="0.000426666667" iyz="0" izz="0.000426666667"/>
    </inertial>
    <visual name="l_ankle_1_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="l_ankle_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000426666667" ixy="0" ixz="0" iyy="0.000426666667" iyz="0" izz="0.000426666667"/>
    </inertial>
    <visual name="l_ankle_2_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="l_foot">
    <inertial>
      <origin xyz="0.02 0.0 -0.045" rpy="0 0 0"/>
      <mass value="1.28369"/>
      <inertia ixx="0.001925535" ixy="0" ixz="0" iyy="0.00818352375" iyz="0" izz="0.00933884475"/>
    </inertial>
    <visual name="l_foot_box_0">
      <origin xyz="0.0 0.0 -0.06" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.27 0.12 0.02"/></geometry>
      <material name="foot"><color rgba="0.25 0.25 0.3 1.0"/></material>
    </visual>
    <collision name="sole">
      <origin xyz="0.0 0.0 -0.06" rpy="0 0 0"/>
      <geometry><box size="0.27 0.12 0.02"/></geometry>
    </collision>
  </link>
  <link name="r_shoulder_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00032"/>
    </inertial>
    <visual name="r_shoulder_1_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="r_shoulder_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00032"/>
    </inertial>
    <visual name="r_shoulder_2_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="r_upper_arm">
    <inertial>
      <origin xyz="0.0 0.0 -0.161616" rpy="0 0 0"/>
      <mass value="1.93927"/>
      <inertia ixx="0.011001677291" ixy="0" ixz="0" iyy="0.012349348931" iyz="0" izz="0.003795495804"/>
    </inertial>
    <visual name="r_upper_arm_cylinder_0">
      <origin xyz="0.0 0.0 -0.14" rpy="0.0 3.14159265359 0.0"/>
      <geometry><cylinder radius="0.062564807999" length="0.154870384001"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
    <visual name="r_upper_arm_sphere_1">
      <origin xyz="0.0 0.0 -0.062564807999" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.062564807999"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
    <visual name="r_upper_arm_sphere_2">
      <origin xyz="0.0 0.0 -0.217435192001" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.062564807999"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
  </link>
  <link name="r_forearm">
    <inertial>
      <origin xyz="0.0 0.0 -0.118924" rpy="0 0 0"/>
      <mass value="1.31794"/>
      <inertia ixx="0.006256537947" ixy="0" ixz="0" iyy="0.006786728867" iyz="0" izz="0.001304406865"/>
    </inertial>
    <visual name="r_forearm_cylinder_0">
      <origin xyz="0.0 0.0 -0.13" rpy="0.0 3.14159265359 0.0"/>
      <geometry><cylinder radius="0.044491158672" length="0.171017682655"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
    <visual name="r_forearm_sphere_1">
      <origin xyz="0.0 0.0 -0.044491158672" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.044491158672"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
    <visual name="r_forearm_sphere_2">
      <origin xyz="0.0 0.0 -0.215508841328" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.044491158672"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
  </link>
  <link name="r_wrist_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000106666667" ixy="0" ixz="0" iyy="0.000106666667" iyz="0" izz="0.000106666667"/>
    </inertial>
    <visual name="r_wrist_1_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="r_wrist_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000106666667" ixy="0" ixz="0" iyy="0.000106666667" iyz="0" izz="0.000106666667"/>
    </inertial>
    <visual name="r_wrist_2_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="r_hand">
    <inertial>
      <origin xyz="0.0 0.0 -0.07" rpy="0 0 0"/>
      <mass value="0.57157"/>
      <inertia ixx="0.001218397993" ixy="0" ixz="0" iyy="0.001825886309" iyz="0" izz="0.000744463123"/>
    </inertial>
    <visual name="r_hand_sphere_0">
      <origin xyz="0.0 0.0 -0.07" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.07432287333"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
  </link>
  <link name="l_shoulder_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00032"/>
    </inertial>
    <visual name="l_shoulder_1_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="l_shoulder_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00032"/>
    </inertial>
    <visual name="l_shoulder_2_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="l_upper_arm">
    <inertial>
      <origin xyz="0.0 0.0 -0.161616" rpy="0 0 0"/>
      <mass value="1.93927"/>
      <inertia ixx="0.011001677291" ixy="0" ixz="0" iyy="0.012349348931" iyz="0" izz="0.003795495804"/>
    </inertial>
    <visual name="l_upper_arm_cylinder_0">
      <origin xyz="0.0 0.0 -0.14" rpy="0.0 3.14159265359 0.0"/>
      <geometry><cylinder radius="0.062564807999" length="0.154870384001"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
    <visual name="l_upper_arm_sphere_1">
      <origin xyz="0.0 0.0 -0.062564807999" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.062564807999"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
    <visual name="l_upper_arm_sphere_2">
      <origin xyz="0.0 0.0 -0.217435192001" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.062564807999"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
  </link>
  <link name="l_forearm">
    <inertial>
      <origin xyz="0.0 0.0 -0.118924" rpy="0 0 0"/>
      <mass value="1.31794"/>
      <inertia ixx="0.006256537947" ixy="0" ixz="0" iyy="0.006786728867" iyz="0" izz="0.001304406865"/>
    </inertial>
    <visual name="l_forearm_cylinder_0">
      <origin xyz="0.0 0.0 -0.13" rpy="0.0 3.14159265359 0.0"/>
      <geometry><cylinder radius="0.044491158672" length="0.171017682655"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
    <visual name="l_forearm_sphere_1">
      <origin xyz="0.0 0.0 -0.044491158672" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.044491158672"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
    <visual name="l_forearm_sphere_2">
      <origin xyz="0.0 0.0 -0.215508841328" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.044491158672"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
  </link>
  <link name="l_wrist_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000106666667" ixy="0" ixz="0" iyy="0.000106666667" iyz="0" izz="0.000106666667"/>
    </inertial>
    <visual name="l_wrist_1_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="l_wrist_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000106666667" ixy="0" ixz="0" iyy="0.000106666667" iyz="0" izz="0.000106666667"/>
    </inertial>
    <visual name="l_wrist_2_sphere_0">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="connector"><color rgba="0.85 0.55 0.2 1.0"/></material>
    </visual>
  </link>
  <link name="l_hand">
    <inertial>
      <origin xyz="0.0 0.0 -0.07" rpy="0 0 0"/>
      <mass value="0.57157"/>
      <inertia ixx="0.001218397993" ixy="0" ixz="0" iyy="0.001825886309" iyz="0" izz="0.000744463123"/>
    </inertial>
    <visual name="l_hand_sphere_0">
      <origin xyz="0.0 0.0 -0.07" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.07432287333"/></geometry>
      <material name="arm"><color rgba="0.35 0.6 0.45 1.0"/></material>
    </visual>
  </link>
  <joint name="r_hip_flex" type="revolute">
    <parent link="pelvis"/>
    <child link="r_hip_1"/>
    <origin xyz="0.0 -0.09 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.8" upper="0.5" effort="600.0" velocity="6.0"/>
  </joint>
  <joint name="r_hip_abd" type="revolute">
    <parent link="r_hip_1"/>
    <child link="r_hip_2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.6" upper="0.4" effort="500.0" velocity="6.0"/>
  </joint>
  <joint name="r_hip_rot" type="revolute">
    <parent link="r_hip_2"/>
    <child link="r_thigh"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.6" upper="0.5" effort="200.0" velocity="6.0"/>
  </joint>
  <joint name="r_knee" type="revolute">
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <origin xyz="0.0 0.0 -0.38" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="0.0" upper="2.2" effort="600.0" velocity="6.0"/>
  </joint>
  <joint name="r_ankle_rot" type="revolute">
    <parent link="r_shank"/>
    <child link="r_ankle_1"/>
    <origin xyz="0.0 0.0 -0.37" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.5" upper="0.5" effort="150.0" velocity="6.0"/>
  </joint>
  <joint name="r_ankle_flex" type="revolute">
    <parent link="r_ankle_1"/>
    <child link="r_ankle_2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.7" upper="0.7" effort="400.0" velocity="6.0"/>
  </joint>
  <joint name="r_ankle_abd" type="revolute">
    <parent link="r_ankle_2"/>
    <child link="r_foot"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.4" upper="0.4" effort="300.0" velocity="6.0"/>
  </joint>
  <joint name="l_hip_flex" type="revolute">
    <parent link="pelvis"/>
    <child link="l_hip_1"/>
    <origin xyz="0.0 0.09 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.8" upper="0.5" effort="600.0" velocity="6.0"/>
  </joint>
  <joint name="l_hip_abd" type="revolute">
    <parent link="l_hip_1"/>
    <child link="l_hip_2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.4" upper="0.6" effort="500.0" velocity="6.0"/>
  </joint>
  <joint name="l_hip_rot" type="revolute">
    <parent link="l_hip_2"/>
    <child link="l_thigh"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.5" upper="0.6" effort="200.0" velocity="6.0"/>
  </joint>
  <joint name="l_knee" type="revolute">
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <origin xyz="0.0 0.0 -0.38" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="0.0" upper="2.2" effort="600.0" velocity="6.0"/>
  </joint>
  <joint name="l_ankle_rot" type="revolute">
    <parent link="l_shank"/>
    <child link="l_ankle_1"/>
    <origin xyz="0.0 0.0 -0.37" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.5" upper="0.5" effort="150.0" velocity="6.0"/>
  </joint>
  <joint name="l_ankle_flex" type="revolute">
    <parent link="l_ankle_1"/>
    <child link="l_ankle_2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.7" upper="0.7" effort="400.0" velocity="6.0"/>
  </joint>
  <joint name="l_ankle_abd" type="revolute">
    <parent link="l_ankle_2"/>
    <child link="l_foot"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.4" upper="0.4" effort="300.0" velocity="6.0"/>
  </joint>
  <joint name="torso_flex" type="revolute">
    <parent link="pelvis"/>
    <child link="waist_1"/>
    <origin xyz="0.0 0.0 0.1" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.5" upper="0.9" effort="500.0" velocity="6.0"/>
  </joint>
  <joint name="torso_abd" type="revolute">
    <parent link="waist_1"/>
    <child link="waist_2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.5" upper="0.5" effort="500.0" velocity="6.0"/>
  </joint>
  <joint name="torso_rot" type="revolute">
    <parent link="waist_2"/>
    <child link="chest"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.7" upper="0.7" effort="300.0" velocity="6.0"/>
  </joint>
  <joint name="r_shoulder_flex" type="revolute">
    <parent link="chest"/>
    <child link="r_shoulder_1"/>
    <origin xyz="0.0 -0.2 0.36" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-2.0" upper="0.8" effort="150.0" velocity="6.0"/>
  </joint>
  <joint name="r_shoulder_abd" type="revolute">
    <parent link="r_shoulder_1"/>
    <child link="r_shoulder_2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-1.5" upper="0.3" effort="150.0" velocity="6.0"/>
  </joint>
  <joint name="r_shoulder_rot" type="revolute">
    <parent link="r_shoulder_2"/>
    <child link="r_upper_arm"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.9" upper="0.9" effort="80.0" velocity="6.0"/>
  </joint>
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/>
    <child link="r_forearm"/>
    <origin xyz="0.0 0.0 -0.28" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-2.0" upper="0.0" effort="100.0" velocity="6.0"/>
  </joint>
  <joint name="r_wrist_rot" type="revolute">
    <parent link="r_forearm"/>
    <child link="r_wrist_1"/>
    <origin xyz="0.0 0.0 -0.26" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.0" upper="1.0" effort="30.0" velocity="6.0"/>
  </joint>
  <joint name="r_wrist_flex" type="revolute">
    <parent link="r_wrist_1"/>
    <child link="r_wrist_2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.8" upper="0.8" effort="30.0" velocity="6.0"/>
  </joint>
  <joint name="r_wrist_abd" type="revolute">
    <parent link="r_wrist_2"/>
    <child link="r_hand"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.4" upper="0.4" effort="30.0" velocity="6.0"/>
  </joint>
  <joint name="l_shoulder_flex" type="revolute">
    <parent link="chest"/>
    <child link="l_shoulder_1"/>
    <origin xyz="0.0 0.2 0.36" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-2.0" upper="0.8" effort="150.0" velocity="6.0"/>
  </joint>
  <joint name="l_shoulder_abd" type="revolute">
    <parent link="l_shoulder_1"/>
    <child link="l_shoulder_2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.3" upper="1.5" effort="150.0" velocity="6.0"/>
  </joint>
  <joint name="l_shoulder_rot" type="revolute">
    <parent link="l_shoulder_2"/>
    <child link="l_upper_arm"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.9" upper="0.9" effort="80.0" velocity="6.0"/>
  </joint>
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/>
    <child link="l_forearm"/>
    <origin xyz="0.0 0.0 -0.28" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-2.0" upper="0.0" effort="100.0" velocity="6.0"/>
  </joint>
  <joint name="l_wrist_rot" type="revolute">
    <parent link="l_forearm"/>
    <child link="l_wrist_1"/>
    <origin xyz="0.0 0.0 -0.26" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.0" upper="1.0" effort="30.0" velocity="6.0"/>
  </joint>
  <joint name="l_wrist_flex" type="revolute">
    <parent link="l_wrist_1"/>
    <child link="l_wrist_2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.8" upper="0.8" effort="30.0" velocity="6.0"/>
  </joint>
  <joint name="l_wrist_abd" type="revolute">
    <parent link="l_wrist_2"/>
    <child link="l_hand"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.4" upper="0.4" effort="30.0" velocity="6.0"/>
  </joint>
  <joint name="neck_flex" type="revolute">
    <parent link="chest"/>
    <child link="neck_1"/>
    <origin xyz="0.0 0.0 0.44" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.6" upper="0.6" effort="40.0" velocity="6.0"/>
  </joint>
  <joint name="neck_abd" type="revolute">
    <parent link="neck_1"/>
    <child link="neck_2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.5" upper="0.5" effort="40.0" velocity="6.0"/>
  </joint>
  <joint name="neck_rot" type="revolute">
    <parent link="neck_2"/>
    <child link="head"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.8" upper="0.8" effort="30.0" velocity="6.0"/>
  </joint>
</robot>
