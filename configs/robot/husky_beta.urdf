<?xml version="1.0"?>
<!--
  Husky-beta-class thruster-assisted quadruped for thrustwalk (simple geometry, no meshes).
  Sources: this header (geometry, limits) and husky_beta.yaml next to this file (masses, servo,
  thruster, stand pose). const = SS-Lab-at-NU/mpc_legged_control huskybeta/const.xacro,
  husky.xacro = same repo's husky_description, pace = SS-Lab-at-NU/pace-sim2real husky_beta.py.
  * Frames: base x forward, y left, z up. Every link frame is parallel to the base frame at q = 0.
  * Trunk 2.2985 kg with the trunk inertia of const,
    inertial origin AT the base link origin (so PyBullet's base pose is the base link frame).
  * Hip (hip_frontal) joints at x = +0.2155 / -0.1805 m, y = +-0.047 m (const), axis +x for
    every leg: positive q moves the foot toward +y (abduction on left legs, adduction on right legs).
  * Sagittal joint 0.065 m outboard of the frontal axis (const hip_offset), axis +y.
  * Thigh 0.180 m, shank 0.333 m (husky.xacro, Husky Carbon v.2 = Husky-beta), hip_sagittal and knee
    both about +y: positive hip_sagittal swings the knee BACKWARD; knee range [-2.6, 0]: the knee
    bends with the knee BEHIND the foot (like Unitree A1/Go1), for all four legs.
  * L_foot: fixed at the shank end, sphere collision r = 0.02 m (contact point 0.02 m below it).
  * L_prop: fixed to the thigh at the knee, 0.06 m outboard along the knee axis. Its local +y axis
    is the knee axis pointing OUTWARD (+y body for left legs, -y body for right legs): that is the
    thrust direction e_i. Disc visual radius 0.1905 m (15 inch propeller).
  * Masses (kg): trunk 2.2985, hip 0.295 (incl. hip_sagittal servo), thigh 0.450 (incl. knee servo),
    shank 0.151, foot 0.05, prop unit 0.15: total 6.6825 kg. The 4 hip_frontal servos are in the trunk.
  * Limits: effort 9.9 N m (hips) / 10.6 N m (knee), velocity 3 rad/s (pace). Position limits are not
    published; chosen [rad]: hip_frontal +-0.8 (covers const's -5..45 deg and the cat gait's
    adduction to the centreline, about -0.35), hip_sagittal [-1.2, 1.8], knee [-2.6, 0] (0 = straight;
    no reverse bend).
  * Nominal stand (husky_beta.yaml): q = (0, 0.6981, -1.0530) for every leg, base 0.470 m high.
-->
<robot name="husky_beta">
  <material name="trunk"><color rgba="0.22 0.24 0.27 1"/></material>
  <material name="grey"><color rgba="0.45 0.47 0.50 1"/></material>
  <material name="servo"><color rgba="0.10 0.10 0.10 1"/></material>
  <material name="carbon"><color rgba="0.15 0.15 0.16 1"/></material>
  <material name="rubber"><color rgba="0.05 0.05 0.05 1"/></material>
  <material name="motor"><color rgba="0.80 0.35 0.10 1"/></material>
  <material name="prop"><color rgba="0.30 0.60 0.95 0.35"/></material>

  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.2985"/>
      <inertia ixx="0.0158533" ixy="-0.0000366" ixz="-0.0000611" iyy="0.0377999" iyz="-0.0000275" izz="0.0456542"/>
    </inertial>
    <visual>
      <origin xyz="0.0175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.46 0.12 0.1"/></geometry>
      <material name="trunk"/>
    </visual>
    <collision>
      <origin xyz="0.0175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.46 0.12 0.1"/></geometry>
    </collision>
  </link>

  <!-- ===================== FL (side +y left) ===================== -->
  <joint name="FL_hip_frontal" type="revolute">
    <parent link="base"/>
    <child link="FL_hip"/>
    <origin xyz="0.2155 0.047 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="9.9" velocity="3.0"/>
  </joint>
  <!-- hip: bracket 0.13 kg + hip_sagittal servo 0.165 kg (XH540-W270) -->
  <link name="FL_hip">
    <inertial>
      <origin xyz="0 0.0283898305 0" rpy="0 0 0"/>
      <mass value="0.295"/>
      <inertia ixx="0.000123263711" ixy="0" ixz="0" iyy="0.000127842604" iyz="0" izz="0.000102827774"/>
    </inertial>
    <visual>
      <origin xyz="0 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.04 0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0.035 0" rpy="0 0 0"/>
      <geometry><box size="0.044 0.0335 0.0585"/></geometry>
      <material name="servo"/>
    </visual>
  </link>
  <joint name="FL_hip_sagittal" type="revolute">
    <parent link="FL_hip"/>
    <child link="FL_thigh"/>
    <origin xyz="0 0.065 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.8" effort="9.9" velocity="3.0"/>
  </joint>
  <!-- thigh 0.18 m: knee servo 0.165 kg near the hip + tube and knee drive 0.285 kg -->
  <link name="FL_thigh">
    <inertial>
      <origin xyz="0 0 -0.0698333333" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.00116294312" ixy="0" ixz="0" iyy="0.00118066344" iyz="0" izz="7.82696875e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.18"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.044 0.0335 0.0585"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.18"/></geometry>
    </collision>
  </link>
  <joint name="FL_knee" type="revolute">
    <parent link="FL_thigh"/>
    <child link="FL_shank"/>
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.0" effort="10.6" velocity="3.0"/>
  </joint>
  <!-- shank 0.333 m: knee hub 0.03 kg + carbon tube 0.121 kg -->
  <link name="FL_shank">
    <inertial>
      <origin xyz="0 0 -0.13342053" rpy="0 0 0"/>
      <mass value="0.151"/>
      <inertia ixx="0.0017923333" ixy="0" ixz="0" iyy="0.0017923333" iyz="0" izz="1.1034e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1665" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.333"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1565" rpy="0 0 0"/>
      <geometry><box size="0.018 0.018 0.313"/></geometry>
    </collision>
  </link>
  <joint name="FL_foot_fixed" type="fixed">
    <parent link="FL_shank"/>
    <child link="FL_foot"/>
    <origin xyz="0 0 -0.333" rpy="0 0 0"/>
  </joint>
  <!-- foot: rubber sphere r = 0.02 m, 0.05 kg; the contact point is 0.02 m below this frame -->
  <link name="FL_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8e-06" ixy="0" ixz="0" iyy="8e-06" iyz="0" izz="8e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="FL_prop_fixed" type="fixed">
    <parent link="FL_thigh"/>
    <child link="FL_prop"/>
    <origin xyz="0 0.06 -0.18" rpy="0 0 0"/>
  </joint>
  <!-- propulsion unit 0.15 kg (motor 0.12 + 15x5.5 rotor 0.03, rotor inertia averaged over a
       revolution). Local +y = knee axis pointing outward = thrust direction. No collision. -->
  <link name="FL_prop">
    <inertial>
      <origin xyz="0 -0.0114 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.00021479475" ixy="0" ixz="0" iyy="0.0003960375" iyz="0" izz="0.00021479475"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.015 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.0235" length="0.03"/></geometry>
      <material name="motor"/>
    </visual>
    <visual>
      <origin xyz="0 0.003 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.004"/></geometry>
      <material name="prop"/>
    </visual>
  </link>

  <!-- ===================== FR (side -y right) ===================== -->
  <joint name="FR_hip_frontal" type="revolute">
    <parent link="base"/>
    <child link="FR_hip"/>
    <origin xyz="0.2155 -0.047 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="9.9" velocity="3.0"/>
  </joint>
  <!-- hip: bracket 0.13 kg + hip_sagittal servo 0.165 kg (XH540-W270) -->
  <link name="FR_hip">
    <inertial>
      <origin xyz="0 -0.0283898305 0" rpy="0 0 0"/>
      <mass value="0.295"/>
      <inertia ixx="0.000123263711" ixy="0" ixz="0" iyy="0.000127842604" iyz="0" izz="0.000102827774"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.04 0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 -0.035 0" rpy="0 0 0"/>
      <geometry><box size="0.044 0.0335 0.0585"/></geometry>
      <material name="servo"/>
    </visual>
  </link>
  <joint name="FR_hip_sagittal" type="revolute">
    <parent link="FR_hip"/>
    <child link="FR_thigh"/>
    <origin xyz="0 -0.065 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.8" effort="9.9" velocity="3.0"/>
  </joint>
  <!-- thigh 0.18 m: knee servo 0.165 kg near the hip + tube and knee drive 0.285 kg -->
  <link name="FR_thigh">
    <inertial>
      <origin xyz="0 0 -0.0698333333" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.00116294312" ixy="0" ixz="0" iyy="0.00118066344" iyz="0" izz="7.82696875e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.18"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.044 0.0335 0.0585"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.18"/></geometry>
    </collision>
  </link>
  <joint name="FR_knee" type="revolute">
    <parent link="FR_thigh"/>
    <child link="FR_shank"/>
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.0" effort="10.6" velocity="3.0"/>
  </joint>
  <!-- shank 0.333 m: knee hub 0.03 kg + carbon tube 0.121 kg -->
  <link name="FR_shank">
    <inertial>
      <origin xyz="0 0 -0.13342053" rpy="0 0 0"/>
      <mass value="0.151"/>
      <inertia ixx="0.0017923333" ixy="0" ixz="0" iyy="0.0017923333" iyz="0" izz="1.1034e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1665" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.333"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1565" rpy="0 0 0"/>
      <geometry><box size="0.018 0.018 0.313"/></geometry>
    </collision>
  </link>
  <joint name="FR_foot_fixed" type="fixed">
    <parent link="FR_shank"/>
    <child link="FR_foot"/>
    <origin xyz="0 0 -0.333" rpy="0 0 0"/>
  </joint>
  <!-- foot: rubber sphere r = 0.02 m, 0.05 kg; the contact point is 0.02 m below this frame -->
  <link name="FR_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8e-06" ixy="0" ixz="0" iyy="8e-06" iyz="0" izz="8e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="FR_prop_fixed" type="fixed">
    <parent link="FR_thigh"/>
    <child link="FR_prop"/>
    <origin xyz="0 -0.06 -0.18" rpy="0 0 3.141592653589793"/>
  </joint>
  <!-- propulsion unit 0.15 kg (motor 0.12 + 15x5.5 rotor 0.03, rotor inertia averaged over a
       revolution). Local +y = knee axis pointing outward = thrust direction. No collision. -->
  <link name="FR_prop">
    <inertial>
      <origin xyz="0 -0.0114 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.00021479475" ixy="0" ixz="0" iyy="0.0003960375" iyz="0" izz="0.00021479475"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.015 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.0235" length="0.03"/></geometry>
      <material name="motor"/>
    </visual>
    <visual>
      <origin xyz="0 0.003 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.004"/></geometry>
      <material name="prop"/>
    </visual>
  </link>

  <!-- ===================== RL (side +y left) ===================== -->
  <joint name="RL_hip_frontal" type="revolute">
    <parent link="base"/>
    <child link="RL_hip"/>
    <origin xyz="-0.1805 0.047 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="9.9" velocity="3.0"/>
  </joint>
  <!-- hip: bracket 0.13 kg + hip_sagittal servo 0.165 kg (XH540-W270) -->
  <link name="RL_hip">
    <inertial>
      <origin xyz="0 0.0283898305 0" rpy="0 0 0"/>
      <mass value="0.295"/>
      <inertia ixx="0.000123263711" ixy="0" ixz="0" iyy="0.000127842604" iyz="0" izz="0.000102827774"/>
    </inertial>
    <visual>
      <origin xyz="0 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.04 0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0.035 0" rpy="0 0 0"/>
      <geometry><box size="0.044 0.0335 0.0585"/></geometry>
      <material name="servo"/>
    </visual>
  </link>
  <joint name="RL_hip_sagittal" type="revolute">
    <parent link="RL_hip"/>
    <child link="RL_thigh"/>
    <origin xyz="0 0.065 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.8" effort="9.9" velocity="3.0"/>
  </joint>
  <!-- thigh 0.18 m: knee servo 0.165 kg near the hip + tube and knee drive 0.285 kg -->
  <link name="RL_thigh">
    <inertial>
      <origin xyz="0 0 -0.0698333333" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.00116294312" ixy="0" ixz="0" iyy="0.00118066344" iyz="0" izz="7.82696875e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.18"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.044 0.0335 0.0585"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.18"/></geometry>
    </collision>
  </link>
  <joint name="RL_knee" type="revolute">
    <parent link="RL_thigh"/>
    <child link="RL_shank"/>
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.0" effort="10.6" velocity="3.0"/>
  </joint>
  <!-- shank 0.333 m: knee hub 0.03 kg + carbon tube 0.121 kg -->
  <link name="RL_shank">
    <inertial>
      <origin xyz="0 0 -0.13342053" rpy="0 0 0"/>
      <mass value="0.151"/>
      <inertia ixx="0.0017923333" ixy="0" ixz="0" iyy="0.0017923333" iyz="0" izz="1.1034e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1665" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.333"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1565" rpy="0 0 0"/>
      <geometry><box size="0.018 0.018 0.313"/></geometry>
    </collision>
  </link>
  <joint name="RL_foot_fixed" type="fixed">
    <parent link="RL_shank"/>
    <child link="RL_foot"/>
    <origin xyz="0 0 -0.333" rpy="0 0 0"/>
  </joint>
  <!-- foot: rubber sphere r = 0.02 m, 0.05 kg; the contact point is 0.02 m below this frame -->
  <link name="RL_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8e-06" ixy="0" ixz="0" iyy="8e-06" iyz="0" izz="8e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="RL_prop_fixed" type="fixed">
    <parent link="RL_thigh"/>
    <child link="RL_prop"/>
    <origin xyz="0 0.06 -0.18" rpy="0 0 0"/>
  </joint>
  <!-- propulsion unit 0.15 kg (motor 0.12 + 15x5.5 rotor 0.03, rotor inertia averaged over a
       revolution). Local +y = knee axis pointing outward = thrust direction. No collision. -->
  <link name="RL_prop">
    <inertial>
      <origin xyz="0 -0.0114 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.00021479475" ixy="0" ixz="0" iyy="0.0003960375" iyz="0" izz="0.00021479475"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.015 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.0235" length="0.03"/></geometry>
      <material name="motor"/>
    </visual>
    <visual>
      <origin xyz="0 0.003 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.004"/></geometry>
      <material name="prop"/>
    </visual>
  </link>

  <!-- ===================== RR (side -y right) ===================== -->
  <joint name="RR_hip_frontal" type="revolute">
    <parent link="base"/>
    <child link="RR_hip"/>
    <origin xyz="-0.1805 -0.047 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="9.9" velocity="3.0"/>
  </joint>
  <!-- hip: bracket 0.13 kg + hip_sagittal servo 0.165 kg (XH540-W270) -->
  <link name="RR_hip">
    <inertial>
      <origin xyz="0 -0.0283898305 0" rpy="0 0 0"/>
      <mass value="0.295"/>
      <inertia ixx="0.000123263711" ixy="0" ixz="0" iyy="0.000127842604" iyz="0" izz="0.000102827774"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.04 0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 -0.035 0" rpy="0 0 0"/>
      <geometry><box size="0.044 0.0335 0.0585"/></geometry>
      <material name="servo"/>
    </visual>
  </link>
  <joint name="RR_hip_sagittal" type="revolute">
    <parent link="RR_hip"/>
    <child link="RR_thigh"/>
    <origin xyz="0 -0.065 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.8" effort="9.9" velocity="3.0"/>
  </joint>
  <!-- thigh 0.18 m: knee servo 0.165 kg near the hip + tube and knee drive 0.285 kg -->
  <link name="RR_thigh">
    <inertial>
      <origin xyz="0 0 -0.0698333333" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.00116294312" ixy="0" ixz="0" iyy="0.00118066344" iyz="0" izz="7.82696875e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.18"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.044 0.0335 0.0585"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.18"/></geometry>
    </collision>
  </link>
  <joint name="RR_knee" type="revolute">
    <parent link="RR_thigh"/>
    <child link="RR_shank"/>
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.0" effort="10.6" velocity="3.0"/>
  </joint>
  <!-- shank 0.333 m: knee hub 0.03 kg + carbon tube 0.121 kg -->
  <link name="RR_shank">
    <inertial>
      <origin xyz="0 0 -0.13342053" rpy="0 0 0"/>
      <mass value="0.151"/>
      <inertia ixx="0.0017923333" ixy="0" ixz="0" iyy="0.0017923333" iyz="0" izz="1.1034e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1665" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.333"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1565" rpy="0 0 0"/>
      <geometry><box size="0.018 0.018 0.313"/></geometry>
    </collision>
  </link>
  <joint name="RR_foot_fixed" type="fixed">
    <parent link="RR_shank"/>
    <child link="RR_foot"/>
    <origin xyz="0 0 -0.333" rpy="0 0 0"/>
  </joint>
  <!-- foot: rubber sphere r = 0.02 m, 0.05 kg; the contact point is 0.02 m below this frame -->
  <link name="RR_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8e-06" ixy="0" ixz="0" iyy="8e-06" iyz="0" izz="8e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="RR_prop_fixed" type="fixed">
    <parent link="RR_thigh"/>
    <child link="RR_prop"/>
    <origin xyz="0 -0.06 -0.18" rpy="0 0 3.141592653589793"/>
  </joint>
  <!-- propulsion unit 0.15 kg (motor 0.12 + 15x5.5 rotor 0.03, rotor inertia averaged over a
       revolution). Local +y = knee axis pointing outward = thrust direction. No collision. -->
  <link name="RR_prop">
    <inertial>
      <origin xyz="0 -0.0114 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.00021479475" ixy="0" ixz="0" iyy="0.0003960375" iyz="0" izz="0.00021479475"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.015 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.0235" length="0.03"/></geometry>
      <material name="motor"/>
    </visual>
    <visual>
      <origin xyz="0 0.003 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.1905" length="0.004"/></geometry>
      <material name="prop"/>
    </visual>
  </link>

</robot>
