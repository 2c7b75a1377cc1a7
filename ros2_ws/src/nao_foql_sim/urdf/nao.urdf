<?xml version="1.0"?>
<!--
  NAO H25 V5 built from primitive shapes for the nao-foql pybullet simulator.

  Sources (published facts; the shapes are this project's own approximation):
  - Link offsets: Aldebaran "H25 - Links" (NAOqi documentation): neck 0.1265 above
    the torso, shoulders (0, +-0.098, 0.100), elbow (0.105, +-0.015, 0),
    wrist 0.05595, hand (0.05775, 0, -0.01231), hips (0, +-0.050, -0.085),
    thigh 0.100, tibia 0.1029, foot height 0.04519.
  - Masses, centres of mass, diagonal inertias, joint limits, efforts and
    velocities: Aldebaran "H25 - Masses/Joints - V5" as exported in
    ros-naoqi/nao_robot nao_description/urdf/naoV50_generated_urdf/{naohead,
    naoarms,naolegs}.xacro. Torso 1.04956 kg, CoM (-0.00413, 0, 0.04342)
    (Aldebaran "H25 - Masses - V5"), inertia of a uniform box of its
    collision shape. Total 5.307 kg (with 1 g each for base_link and laser).
  - Head top: Head/Touch/Middle sensor 0.1099 m above the Head frame
    (nao_description naoV40 nao_sensors.xacro).

  Frames (REP 103: x forward, y left, z up):
  - base_link: the torso projected on the ground (between the soles).
  - torso: NAOqi's Torso frame, 0.33309 m above the ground with straight legs
    (0.085 + 0.100 + 0.1029 + 0.04519).
  - laser: the scan plane of the laser head (Hokuyo URG-04LX class) that
    replaces the top of NAO's head, assumed 0.120 m above the Head frame, i.e.
    about 10 mm above the standard head's top. No published figure was found
    for this offset. With the head joints at zero it is 0.5796 m above
    base_link, so obstacles must be taller than that to be seen.

  26 revolute joints, 25 DOF: RHipYawPitch is one motor with LHipYawPitch on
  the real robot (mimic below; pybullet ignores mimic, the simulator sets both).
  LHand/RHand are the normalised hand opening (0 closed .. 1 open) as in NAOqi.
-->
<robot name="nao_h25_v5_primitive">
  <material name="grey"><color rgba="0.85 0.85 0.85 1"/></material>
  <material name="dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="base_link_to_torso" type="fixed">
    <parent link="base_link"/>
    <child link="torso"/>
    <origin xyz="0 0 0.33309" rpy="0 0 0"/>
  </joint>
  <link name="torso">
    <inertial>
      <origin xyz="-0.00413 0 0.04342" rpy="0 0 0"/>
      <mass value="1.04956"/>
      <inertia ixx="0.004417" ixy="0" ixz="0" iyy="0.003866" iyz="0" izz="0.001968"/>
    </inertial>
    <visual>
      <origin xyz="-0.005 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.09 0.12 0.19"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="-0.005 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.09 0.12 0.19"/></geometry>
    </collision>
  </link>
  <joint name="HeadYaw" type="revolute">
    <parent link="torso"/>
    <child link="Neck"/>
    <origin xyz="0 0 0.1265" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.08567" upper="2.08567" effort="1.2" velocity="8.26797"/>
  </joint>
  <link name="Neck">
    <inertial>
      <origin xyz="-1e-05 0 -0.02742" rpy="0 0 0"/>
      <mass value="0.07842"/>
      <inertia ixx="7.4993e-05" ixy="0" ixz="0" iyy="7.6e-05" iyz="0" izz="5.53373e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="HeadPitch" type="revolute">
    <parent link="Neck"/>
    <child link="Head"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.671952" upper="0.514872" effort="1.2" velocity="7.19407"/>
  </joint>
  <link name="Head">
    <inertial>
      <origin xyz="-0.00112 0 0.05258" rpy="0 0 0"/>
      <mass value="0.60533"/>
      <inertia ixx="0.0026313" ixy="0" ixz="0" iyy="0.00249112" iyz="0" izz="0.000985736"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.052" rpy="0 0 0"/>
      <geometry><sphere radius="0.058"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.052" rpy="0 0 0"/>
      <geometry><sphere radius="0.058"/></geometry>
    </collision>
  </link>
  <joint name="laser_joint" type="fixed">
    <parent link="Head"/>
    <child link="laser"/>
    <origin xyz="0 0 0.120" rpy="0 0 0"/>
  </joint>
  <link name="laser">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="LShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="LShoulder"/>
    <origin xyz="0 0.098 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" effort="1.2" velocity="8.26797"/>
  </joint>
  <link name="LShoulder">
    <inertial>
      <origin xyz="-0.00165 -0.02663 0.00014" rpy="0 0 0"/>
      <mass value="0.09304"/>
      <inertia ixx="8.42843e-05" ixy="0" ixz="0" iyy="1.41556e-05" iyz="0" izz="8.64195e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="LShoulderRoll" type="revolute">
    <parent link="LShoulder"/>
    <child link="LBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.314159" upper="1.32645" effort="1.2" velocity="7.19407"/>
  </joint>
  <link name="LBicep">
    <inertial>
      <origin xyz="0.02455 0.00563 0.0033" rpy="0 0 0"/>
      <mass value="0.15777"/>
      <inertia ixx="9.38999e-05" ixy="0" ixz="0" iyy="0.000371519" iyz="0" izz="0.000341901"/>
    </inertial>
    <visual>
      <origin xyz="0.055 0.008 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.028" length="0.08"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.055 0.008 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.028" length="0.08"/></geometry>
    </collision>
  </link>
  <joint name="LElbowYaw" type="revolute">
    <parent link="LBicep"/>
    <child link="LElbow"/>
    <origin xyz="0.105 0.015 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" effort="1.2" velocity="8.26797"/>
  </joint>
  <link name="LElbow">
    <inertial>
      <origin xyz="-0.02744 0 -0.00014" rpy="0 0 0"/>
      <mass value="0.06483"/>
      <inertia ixx="5.59715e-06" ixy="0" ixz="0" iyy="7.54331e-05" iyz="0" izz="7.64434e-05"/>
    </inertial>
  </link>
  <joint name="LElbowRoll" type="revolute">
    <parent link="LElbow"/>
    <child link="LForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.54462" upper="-0.0349066" effort="1.2" velocity="7.19407"/>
  </joint>
  <link name="LForeArm">
    <inertial>
      <origin xyz="0.02556 0.00281 0.00076" rpy="0 0 0"/>
      <mass value="0.07761"/>
      <inertia ixx="2.53322e-05" ixy="0" ixz="0" iyy="8.91322e-05" iyz="0" izz="8.72873e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.03 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.024" length="0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.03 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.024" length="0.05"/></geometry>
    </collision>
  </link>
  <joint name="LWristYaw" type="revolute">
    <parent link="LForeArm"/>
    <child link="l_wrist"/>
    <origin xyz="0.05595 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" effort="0.76" velocity="24.6229"/>
  </joint>
  <link name="l_wrist">
    <inertial>
      <origin xyz="0.03434 -0.00088 0.00308" rpy="0 0 0"/>
      <mass value="0.18533"/>
      <inertia ixx="7.05493e-05" ixy="0" ixz="0" iyy="0.000356062" iyz="0" izz="0.000351919"/>
    </inertial>
    <visual>
      <origin xyz="0.035 0 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.06 0.035 0.045"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.035 0 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.06 0.035 0.045"/></geometry>
    </collision>
  </link>
  <joint name="LHand" type="revolute">
    <parent link="l_wrist"/>
    <child link="l_gripper"/>
    <origin xyz="0.05775 0 -0.01231" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="1.0" effort="0.177576" velocity="3.0"/>
  </joint>
  <link name="l_gripper">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2e-06"/>
      <inertia ixx="1.1e-09" ixy="0" ixz="0" iyy="1.1e-09" iyz="0" izz="1.1e-09"/>
    </inertial>
  </link>
  <joint name="RShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="RShoulder"/>
    <origin xyz="0 -0.098 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" effort="1.2" velocity="8.26797"/>
  </joint>
  <link name="RShoulder">
    <inertial>
      <origin xyz="-0.00165 0.02663 0.00014" rpy="0 0 0"/>
      <mass value="0.09304"/>
      <inertia ixx="8.42843e-05" ixy="0" ixz="0" iyy="1.41556e-05" iyz="0" izz="8.64195e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="RShoulderRoll" type="revolute">
    <parent link="RShoulder"/>
    <child link="RBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.32645" upper="0.314159" effort="1.2" velocity="7.19407"/>
  </joint>
  <link name="RBicep">
    <inertial>
      <origin xyz="0.02455 -0.00563 0.0033" rpy="0 0 0"/>
      <mass value="0.15777"/>
      <inertia ixx="9.38999e-05" ixy="0" ixz="0" iyy="0.000371519" iyz="0" izz="0.000341901"/>
    </inertial>
    <visual>
      <origin xyz="0.055 -0.008 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.028" length="0.08"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.055 -0.008 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.028" length="0.08"/></geometry>
    </collision>
  </link>
  <joint name="RElbowYaw" type="revolute">
    <parent link="RBicep"/>
    <child link="RElbow"/>
    <origin xyz="0.105 -0.015 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" effort="1.2" velocity="8.26797"/>
  </joint>
  <link name="RElbow">
    <inertial>
      <origin xyz="-0.02744 0 -0.00014" rpy="0 0 0"/>
      <mass value="0.06483"/>
      <inertia ixx="5.59715e-06" ixy="0" ixz="0" iyy="7.54331e-05" iyz="0" izz="7.64434e-05"/>
    </inertial>
  </link>
  <joint name="RElbowRoll" type="revolute">
    <parent link="RElbow"/>
    <child link="RForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0349066" upper="1.54462" effort="1.2" velocity="7.19407"/>
  </joint>
  <link name="RForeArm">
    <inertial>
      <origin xyz="0.02556 -0.00281 0.00076" rpy="0 0 0"/>
      <mass value="0.07761"/>
      <inertia ixx="2.53322e-05" ixy="0" ixz="0" iyy="8.91322e-05" iyz="0" izz="8.72873e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.03 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.024" length="0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.03 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.024" length="0.05"/></geometry>
    </collision>
  </link>
  <joint name="RWristYaw" type="revolute">
    <parent link="RForeArm"/>
    <child link="r_wrist"/>
    <origin xyz="0.05595 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" effort="0.76" velocity="24.6229"/>
  </joint>
  <link name="r_wrist">
    <inertial>
      <origin xyz="0.03434 0.00088 0.00308" rpy="0 0 0"/>
      <mass value="0.18533"/>
      <inertia ixx="7.05493e-05" ixy="0" ixz="0" iyy="0.000356062" iyz="0" izz="0.000351919"/>
    </inertial>
    <visual>
      <origin xyz="0.035 0 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.06 0.035 0.045"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.035 0 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.06 0.035 0.045"/></geometry>
    </collision>
  </link>
  <joint name="RHand" type="revolute">
    <parent link="r_wrist"/>
    <child link="r_gripper"/>
    <origin xyz="0.05775 0 -0.01231" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="1.0" effort="0.177576" velocity="3.0"/>
  </joint>
  <link name="r_gripper">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2e-06"/>
      <inertia ixx="1.1e-09" ixy="0" ixz="0" iyy="1.1e-09" iyz="0" izz="1.1e-09"/>
    </inertial>
  </link>
  <joint name="LHipYawPitch" type="revolute">
    <parent link="torso"/>
    <child link="LPelvis"/>
    <origin xyz="0 0.05 -0.085" rpy="0 0 0"/>
    <axis xyz="0 0.707107 -0.707107"/>
    <limit lower="-1.14529" upper="0.740718" effort="3.2" velocity="4.16174"/>
  </joint>
  <link name="LPelvis">
    <inertial>
      <origin xyz="-0.00781 -0.01114 0.02661" rpy="0 0 0"/>
      <mass value="0.06981"/>
      <inertia ixx="8.15023e-05" ixy="0" ixz="0" iyy="0.000101326" iyz="0" izz="6.26236e-05"/>
    </inertial>
  </link>
  <joint name="LHipRoll" type="revolute">
    <parent link="LPelvis"/>
    <child link="LHip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.379435" upper="0.79046" effort="3.2" velocity="4.16174"/>
  </joint>
  <link name="LHip">
    <inertial>
      <origin xyz="-0.01549 0.00029 -0.00515" rpy="0 0 0"/>
      <mass value="0.14053"/>
      <inertia ixx="2.75835e-05" ixy="0" ixz="0" iyy="9.82706e-05" iyz="0" izz="8.80997e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="LHipPitch" type="revolute">
    <parent link="LHip"/>
    <child link="LThigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.53589" upper="0.48398" effort="3.2" velocity="6.40239"/>
  </joint>
  <link name="LThigh">
    <inertial>
      <origin xyz="0.00138 0.00221 -0.05373" rpy="0 0 0"/>
      <mass value="0.38968"/>
      <inertia ixx="0.00163672" ixy="0" ixz="0" iyy="0.00159107" iyz="0" izz="0.000303743"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.09"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.09"/></geometry>
    </collision>
  </link>
  <joint name="LKneePitch" type="revolute">
    <parent link="LThigh"/>
    <child link="LTibia"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.0923279" upper="2.11255" effort="3.2" velocity="6.40239"/>
  </joint>
  <link name="LTibia">
    <inertial>
      <origin xyz="0.00453 0.00225 -0.04936" rpy="0 0 0"/>
      <mass value="0.30142"/>
      <inertia ixx="0.00118208" ixy="0" ixz="0" iyy="0.00112865" iyz="0" izz="0.000193227"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0515" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.09"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0515" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.09"/></geometry>
    </collision>
  </link>
  <joint name="LAnklePitch" type="revolute">
    <parent link="LTibia"/>
    <child link="LAnkle"/>
    <origin xyz="0 0 -0.1029" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.18944" upper="0.922581" effort="3.2" velocity="6.40239"/>
  </joint>
  <link name="LAnkle">
    <inertial>
      <origin xyz="0.00045 0.00029 0.00685" rpy="0 0 0"/>
      <mass value="0.13416"/>
      <inertia ixx="3.85098e-05" ixy="0" ixz="0" iyy="7.42653e-05" iyz="0" izz="5.48654e-05"/>
    </inertial>
  </link>
  <joint name="LAnkleRoll" type="revolute">
    <parent link="LAnkle"/>
    <child link="LFoot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.397761" upper="0.768992" effort="3.2" velocity="4.16174"/>
  </joint>
  <link name="LFoot">
    <inertial>
      <origin xyz="0.02542 0.0033 -0.03239" rpy="0 0 0"/>
      <mass value="0.17184"/>
      <inertia ixx="0.000269442" ixy="0" ixz="0" iyy="0.000644343" iyz="0" izz="0.000525757"/>
    </inertial>
    <visual>
      <origin xyz="0.0315 0.006 -0.02519" rpy="0 0 0"/>
      <geometry><box size="0.157 0.088 0.04"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.0315 0.006 -0.02519" rpy="0 0 0"/>
      <geometry><box size="0.157 0.088 0.04"/></geometry>
    </collision>
  </link>
  <joint name="RHipYawPitch" type="revolute">
    <parent link="torso"/>
    <child link="RPelvis"/>
    <origin xyz="0 -0.05 -0.085" rpy="0 0 0"/>
    <axis xyz="0 0.707107 0.707107"/>
    <limit lower="-1.14529" upper="0.740718" effort="3.2" velocity="4.16174"/>
    <mimic joint="LHipYawPitch" multiplier="1" offset="0"/>
  </joint>
  <link name="RPelvis">
    <inertial>
      <origin xyz="-0.00781 0.01114 0.02661" rpy="0 0 0"/>
      <mass value="0.06981"/>
      <inertia ixx="8.15023e-05" ixy="0" ixz="0" iyy="0.000101326" iyz="0" izz="6.26236e-05"/>
    </inertial>
  </link>
  <joint name="RHipRoll" type="revolute">
    <parent link="RPelvis"/>
    <child link="RHip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.79046" upper="0.379435" effort="3.2" velocity="4.16174"/>
  </joint>
  <link name="RHip">
    <inertial>
      <origin xyz="-0.01549 -0.00029 -0.00515" rpy="0 0 0"/>
      <mass value="0.14053"/>
      <inertia ixx="2.75835e-05" ixy="0" ixz="0" iyy="9.82706e-05" iyz="0" izz="8.80997e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="RHipPitch" type="revolute">
    <parent link="RHip"/>
    <child link="RThigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.53589" upper="0.48398" effort="3.2" velocity="6.40239"/>
  </joint>
  <link name="RThigh">
    <inertial>
      <origin xyz="0.00138 -0.00221 -0.05373" rpy="0 0 0"/>
      <mass value="0.38968"/>
      <inertia ixx="0.00163672" ixy="0" ixz="0" iyy="0.00159107" iyz="0" izz="0.000303743"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.09"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.09"/></geometry>
    </collision>
  </link>
  <joint name="RKneePitch" type="revolute">
    <parent link="RThigh"/>
    <child link="RTibia"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.0923279" upper="2.11255" effort="3.2" velocity="6.40239"/>
  </joint>
  <link name="RTibia">
    <inertial>
      <origin xyz="0.00453 -0.00225 -0.04936" rpy="0 0 0"/>
      <mass value="0.30142"/>
      <inertia ixx="0.00118208" ixy="0" ixz="0" iyy="0.00112865" iyz="0" izz="0.000193227"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0515" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.09"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0515" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.09"/></geometry>
    </collision>
  </link>
  <joint name="RAnklePitch" type="revolute">
    <parent link="RTibia"/>
    <child link="RAnkle"/>
    <origin xyz="0 0 -0.1029" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.1863" upper="0.932006" effort="3.2" velocity="6.40239"/>
  </joint>
  <link name="RAnkle">
    <inertial>
      <origin xyz="0.00045 -0.00029 0.00685" rpy="0 0 0"/>
      <mass value="0.13416"/>
      <inertia ixx="3.85098e-05" ixy="0" ixz="0" iyy="7.42653e-05" iyz="0" izz="5.48654e-05"/>
    </inertial>
  </link>
  <joint name="RAnkleRoll" type="revolute">
    <parent link="RAnkle"/>
    <child link="RFoot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.768992" upper="0.397935" effort="3.2" velocity="4.16174"/>
  </joint>
  <link name="RFoot">
    <inertial>
      <origin xyz="0.02542 -0.0033 -0.03239" rpy="0 0 0"/>
      <mass value="0.17184"/>
      <inertia ixx="0.000269442" ixy="0" ixz="0" iyy="0.000644343" iyz="0" izz="0.000525757"/>
    </inertial>
    <visual>
      <origin xyz="0.0315 -0.006 -0.02519" rpy="0 0 0"/>
      <geometry><box size="0.157 0.088 0.04"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.0315 -0.006 -0.02519" rpy="0 0 0"/>
      <geometry><box size="0.157 0.088 0.04"/></geometry>
    </collision>
  </link>
</robot>
