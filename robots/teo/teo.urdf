<?xml version="1.0"?>
<!-- Generated from robots/teo/robot.yaml by `cgda robot urdf`; do not edit. -->
<robot name="teo">
  <material name="body">
    <color rgba="0.25 0.25 0.28 1" />
  </material>
  <material name="arm">
    <color rgba="0.79 0.82 0.93 1" />
  </material>
  <link name="RootWaist">
    <inertial>
      <origin xyz="-0.010985 -0.000323 0.033148" rpy="0 0 0" />
      <mass value="2.5" />
      <inertia ixx="0.038530767" ixy="-1.35e-07" ixz="0.000238121" iyy="0.017354343" iyz="0" izz="0.053231634" />
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0" />
      <geometry>
        <box size="0.2 0.34 0.12" />
      </geometry>
      <material name="body" />
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0" />
      <geometry>
        <box size="0.2 0.34 0.12" />
      </geometry>
    </collision>
  </link>
  <link name="Trunk">
    <inertial>
      <origin xyz="0.030673 -0.007423 0.204948" rpy="0 0 0" />
      <mass value="15.23545" />
      <inertia ixx="0.391274" ixy="0.000391155" ixz="0.004007012" iyy="0.182177171" iyz="0.00245431" izz="0.26603445" />
    </inertial>
    <visual>
      <origin xyz="0 0 0.1868" rpy="0 0 0" />
      <geometry>
        <box size="0.24 0.4 0.38" />
      </geometry>
      <material name="body" />
    </visual>
    <collision>
      <origin xyz="0 0 0.1868" rpy="0 0 0" />
      <geometry>
        <box size="0.24 0.4 0.38" />
      </geometry>
    </collision>
  </link>
  <joint name="Trunk_joint" type="fixed">
    <origin xyz="0 0 0.1932" rpy="0 0 0" />
    <parent link="RootWaist" />
    <child link="Trunk" />
  </joint>
  <link name="Head">
    <inertial>
      <origin xyz="-0.001719 7e-06 0.051285" rpy="0 0 0" />
      <mass value="3" />
      <inertia ixx="0.022502373" ixy="-5.58e-07" ixz="0.000358245" iyy="0.023234397" iyz="2.6912e-05" izz="0.011937766" />
    </inertial>
    <visual>
      <origin xyz="0 0 0.0175" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.04" length="0.07" />
      </geometry>
      <material name="body" />
    </visual>
    <visual>
      <origin xyz="-0.12 0 0.1168" rpy="0 0 0" />
      <geometry>
        <box size="0.15 0.18 0.17" />
      </geometry>
      <material name="body" />
    </visual>
    <collision>
      <origin xyz="0 0 0.0175" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.04" length="0.07" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.12 0 0.1168" rpy="0 0 0" />
      <geometry>
        <box size="0.15 0.18 0.17" />
      </geometry>
    </collision>
  </link>
  <joint name="Head_joint" type="fixed">
    <origin xyz="0 0 0.435" rpy="0 0 0" />
    <parent link="Trunk" />
    <child link="Head" />
  </joint>
  <link name="xtion">
    <inertial>
      <origin xyz="0 0.720442 0.044" rpy="0 0 0" />
      <mass value="0.0001" />
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="1e-09" />
    </inertial>
  </link>
  <joint name="xtion_joint" type="fixed">
    <origin xyz="-0.044 0 0.092242" rpy="-1.570796327 0 -1.570796327" />
    <parent link="Head" />
    <child link="xtion" />
  </joint>
  <link name="FrontalLeftShoulder_link">
    <inertial>
      <origin xyz="0.008165 -0.002272 -0.027794" rpy="0 0 0" />
      <mass value="2" />
      <inertia ixx="0.00409322" ixy="-1.17e-05" ixz="0.000280493" iyy="0.004226791" iyz="-8.55e-05" izz="0.00212734" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
  </link>
  <joint name="FrontalLeftShoulder" type="revolute">
    <origin xyz="0 0.3469 0.305" rpy="-1.570796327 -1.570796327 0" />
    <parent link="Trunk" />
    <child link="FrontalLeftShoulder_link" />
    <axis xyz="0 0 1" />
    <limit lower="-1.689478716" upper="1.975712713" effort="85.28" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="SagittalLeftShoulder_link">
    <inertial>
      <origin xyz="-0.027619 -0.004957 -0.008047" rpy="0 0 0" />
      <mass value="1" />
      <inertia ixx="0.001173531" ixy="0.000163004" ixz="-0.000214885" iyy="0.002187768" iyz="-6.9e-05" izz="0.001610921" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
  </link>
  <joint name="SagittalLeftShoulder" type="revolute">
    <origin xyz="0 0 0" rpy="-1.570796327 0 0" />
    <parent link="FrontalLeftShoulder_link" />
    <child link="SagittalLeftShoulder_link" />
    <axis xyz="0 0 1" />
    <limit lower="-0.4171336912" upper="1.335176878" effort="85.28" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="AxialLeftShoulder_link">
    <inertial>
      <origin xyz="0.000269 0.000172 -0.228351" rpy="0 0 0" />
      <mass value="1" />
      <inertia ixx="0.006741634" ixy="0" ixz="3.97e-05" iyy="0.006925108" iyz="0" izz="0.000611796" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0 0 -0.164505" rpy="3.141592654 0 3.141592654" />
      <geometry>
        <cylinder radius="0.036" length="0.32901" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.164505" rpy="3.141592654 0 3.141592654" />
      <geometry>
        <cylinder radius="0.036" length="0.32901" />
      </geometry>
    </collision>
  </link>
  <joint name="AxialLeftShoulder" type="revolute">
    <origin xyz="0 0 0" rpy="-1.570796327 0 -1.570796327" />
    <parent link="SagittalLeftShoulder_link" />
    <child link="AxialLeftShoulder_link" />
    <axis xyz="0 0 1" />
    <limit lower="-0.900589894" upper="1.467821901" effort="101" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="FrontalLeftElbow_link">
    <inertial>
      <origin xyz="0.000287 0.053175 -9.6e-05" rpy="0 0 0" />
      <mass value="1" />
      <inertia ixx="0.002590029" ixy="0" ixz="0" iyy="0.000446024" iyz="0" izz="0.00262307" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
  </link>
  <joint name="FrontalLeftElbow" type="revolute">
    <origin xyz="0 0 -0.32901" rpy="-1.570796327 0 -1.570796327" />
    <parent link="AxialLeftShoulder_link" />
    <child link="FrontalLeftElbow_link" />
    <axis xyz="0 0 1" />
    <limit lower="-1.764527874" upper="1.689478716" effort="85.28" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="AxialLeftWrist_link">
    <inertial>
      <origin xyz="-0.001151 0.000623 -0.19036" rpy="0 0 0" />
      <mass value="0.63149" />
      <inertia ixx="0.000701463" ixy="-1.05e-05" ixz="-1.09e-05" iyy="0.000612806" iyz="1.15e-05" izz="0.000326949" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0 0 -0.1075" rpy="3.141592654 0 3.141592654" />
      <geometry>
        <cylinder radius="0.036" length="0.215" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.1075" rpy="3.141592654 0 3.141592654" />
      <geometry>
        <cylinder radius="0.036" length="0.215" />
      </geometry>
    </collision>
  </link>
  <joint name="AxialLeftWrist" type="revolute">
    <origin xyz="0 0 0" rpy="1.570796327 0 0" />
    <parent link="FrontalLeftElbow_link" />
    <child link="AxialLeftWrist_link" />
    <axis xyz="0 0 1" />
    <limit lower="-1.768018532" upper="1.333431548" effort="101" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="FrontalLeftWrist_link">
    <inertial>
      <origin xyz="-0.002314 0.108635 9e-05" rpy="0 0 0" />
      <mass value="1.17" />
      <inertia ixx="0.005330647" ixy="-0.000100487" ixz="1.28e-07" iyy="0.000882489" iyz="8.07e-06" izz="0.005345282" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0 0.045 0" rpy="-1.570796327 0 0" />
      <geometry>
        <cylinder radius="0.036" length="0.09" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0 0.13875 0" rpy="-1.570796327 0 0" />
      <geometry>
        <cylinder radius="0.036" length="0.0975" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.045 0" rpy="-1.570796327 0 0" />
      <geometry>
        <cylinder radius="0.036" length="0.09" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.13875 0" rpy="-1.570796327 0 0" />
      <geometry>
        <cylinder radius="0.036" length="0.0975" />
      </geometry>
    </collision>
  </link>
  <joint name="FrontalLeftWrist" type="revolute">
    <origin xyz="0 0 -0.215" rpy="-1.570796327 0 0" />
    <parent link="AxialLeftWrist_link" />
    <child link="FrontalLeftWrist_link" />
    <axis xyz="0 0 1" />
    <limit lower="-1.977458042" upper="1.069886832" effort="22.592" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="leftArmTool">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.0001" />
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="1e-09" />
    </inertial>
  </link>
  <joint name="leftArmTool_joint" type="fixed">
    <origin xyz="0 0.1875 0" rpy="1.570796327 0 3.141592654" />
    <parent link="FrontalLeftWrist_link" />
    <child link="leftArmTool" />
  </joint>
  <link name="FrontalRightShoulder_link">
    <inertial>
      <origin xyz="0.008456 -0.002267 0.027816" rpy="0 0 0" />
      <mass value="2" />
      <inertia ixx="0.004093161" ixy="-1.17e-05" ixz="-0.000280493" iyy="0.004226791" iyz="8.44e-05" izz="0.002127281" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
  </link>
  <joint name="FrontalRightShoulder" type="revolute">
    <origin xyz="0 -0.3469 0.305" rpy="-1.570796327 -1.570796327 0" />
    <parent link="Trunk" />
    <child link="FrontalRightShoulder_link" />
    <axis xyz="0 0 1" />
    <limit lower="-1.712167996" upper="1.850049007" effort="85.28" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="SagittalRightShoulder_link">
    <inertial>
      <origin xyz="-0.027321 0.004846 -0.008472" rpy="0 0 0" />
      <mass value="1" />
      <inertia ixx="0.001173533" ixy="6.9e-05" ixz="-0.000214886" iyy="0.002187776" iyz="6.9e-05" izz="0.001610932" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
  </link>
  <joint name="SagittalRightShoulder" type="revolute">
    <origin xyz="0 0 0" rpy="-1.570796327 0 0" />
    <parent link="FrontalRightShoulder_link" />
    <child link="SagittalRightShoulder_link" />
    <axis xyz="0 0 1" />
    <limit lower="-1.317723585" upper="0.3909537524" effort="85.28" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="AxialRightShoulder_link">
    <inertial>
      <origin xyz="0.000225 -0.000347 -0.221618" rpy="0 0 0" />
      <mass value="1" />
      <inertia ixx="0.006741634" ixy="0" ixz="-3.97e-05" iyy="0.006925108" iyz="0" izz="0.000611796" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0 0 -0.164505" rpy="3.141592654 0 3.141592654" />
      <geometry>
        <cylinder radius="0.036" length="0.32901" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.164505" rpy="3.141592654 0 3.141592654" />
      <geometry>
        <cylinder radius="0.036" length="0.32901" />
      </geometry>
    </collision>
  </link>
  <joint name="AxialRightShoulder" type="revolute">
    <origin xyz="0 0 0" rpy="-1.570796327 0 -1.570796327" />
    <parent link="SagittalRightShoulder_link" />
    <child link="AxialRightShoulder_link" />
    <axis xyz="0 0 1" />
    <limit lower="-1.398008731" upper="0.9948376736" effort="53.3" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="FrontalRightElbow_link">
    <inertial>
      <origin xyz="0.000237 0.04997 -6e-05" rpy="0 0 0" />
      <mass value="1" />
      <inertia ixx="0.002590029" ixy="0" ixz="0" iyy="0.000446024" iyz="0" izz="0.00262307" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
  </link>
  <joint name="FrontalRightElbow" type="revolute">
    <origin xyz="0 0 -0.32901" rpy="-1.570796327 0 -1.570796327" />
    <parent link="AxialRightShoulder_link" />
    <child link="FrontalRightElbow_link" />
    <axis xyz="0 0 1" />
    <limit lower="-1.738347935" upper="1.717403984" effort="85.28" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="AxialRightWrist_link">
    <inertial>
      <origin xyz="-0.001151 0.000583 -0.19036" rpy="0 0 0" />
      <mass value="0.63149" />
      <inertia ixx="0.000701463" ixy="-1.05e-05" ixz="-1.09e-05" iyy="0.000612806" iyz="1.15e-05" izz="0.000326949" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0 0 -0.1075" rpy="3.141592654 0 3.141592654" />
      <geometry>
        <cylinder radius="0.036" length="0.215" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.1075" rpy="3.141592654 0 3.141592654" />
      <geometry>
        <cylinder radius="0.036" length="0.215" />
      </geometry>
    </collision>
  </link>
  <joint name="AxialRightWrist" type="revolute">
    <origin xyz="0 0 0" rpy="1.570796327 0 0" />
    <parent link="FrontalRightElbow_link" />
    <child link="AxialRightWrist_link" />
    <axis xyz="0 0 1" />
    <limit lower="-1.403244719" upper="1.738347935" effort="101" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="FrontalRightWrist_link">
    <inertial>
      <origin xyz="-0.002314 0.108635 5e-05" rpy="0 0 0" />
      <mass value="1.17" />
      <inertia ixx="0.005329957" ixy="-0.000114751" ixz="1.02e-07" iyy="0.000883179" iyz="8.07e-06" izz="0.005345282" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0 0.045 0" rpy="-1.570796327 0 0" />
      <geometry>
        <cylinder radius="0.036" length="0.09" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0 0.13875 0" rpy="-1.570796327 0 0" />
      <geometry>
        <cylinder radius="0.036" length="0.0975" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.045" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.045 0" rpy="-1.570796327 0 0" />
      <geometry>
        <cylinder radius="0.036" length="0.09" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.13875 0" rpy="-1.570796327 0 0" />
      <geometry>
        <cylinder radius="0.036" length="0.0975" />
      </geometry>
    </collision>
  </link>
  <joint name="FrontalRightWrist" type="revolute">
    <origin xyz="0 0 -0.215" rpy="-1.570796327 0 0" />
    <parent link="AxialRightWrist_link" />
    <child link="FrontalRightWrist_link" />
    <axis xyz="0 0 1" />
    <limit lower="-2.008873969" upper="0.7801621756" effort="22.592" velocity="0.872664626" />
    <dynamics damping="0.6472" friction="7.907" />
  </joint>
  <link name="rightArmTool">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.0001" />
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="1e-09" />
    </inertial>
  </link>
  <joint name="rightArmTool_joint" type="fixed">
    <origin xyz="0 0.1875 0" rpy="1.570796327 0 3.141592654" />
    <parent link="FrontalRightWrist_link" />
    <child link="rightArmTool" />
  </joint>
</robot>
