<?xml version="1.0"?>
<!-- Generated from robots/planar3/robot.yaml by `cgda robot urdf`; do not edit. -->
<robot name="planar3">
  <material name="body">
    <color rgba="0.25 0.25 0.28 1" />
  </material>
  <material name="arm">
    <color rgba="0.79 0.82 0.93 1" />
  </material>
  <link name="pedestal">
    <inertial>
      <origin xyz="0 0 0.22" rpy="0 0 0" />
      <mass value="10" />
      <inertia ixx="0.1805" ixy="0" ixz="0" iyy="0.1805" iyz="0" izz="0.0405" />
    </inertial>
    <visual>
      <origin xyz="0 0 0.22" rpy="0 0 0" />
      <geometry>
        <box size="0.18 0.18 0.44" />
      </geometry>
      <material name="body" />
    </visual>
    <collision>
      <origin xyz="0 0 0.22" rpy="0 0 0" />
      <geometry>
        <box size="0.18 0.18 0.44" />
      </geometry>
    </collision>
  </link>
  <link name="Shoulder_link">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0" />
      <mass value="2" />
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.026667" iyz="0" izz="0.026667" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.035" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.570796327 0" />
      <geometry>
        <cylinder radius="0.028" length="0.4" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.035" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.2 0 0" rpy="0 1.570796327 0" />
      <geometry>
        <cylinder radius="0.028" length="0.4" />
      </geometry>
    </collision>
  </link>
  <joint name="Shoulder" type="revolute">
    <origin xyz="0 0 0.5" rpy="1.570796327 0 0" />
    <parent link="pedestal" />
    <child link="Shoulder_link" />
    <axis xyz="0 0 1" />
    <limit lower="-1.570796327" upper="2.094395102" effort="40" velocity="1.047197551" />
    <dynamics damping="0" friction="0" />
  </joint>
  <link name="Elbow_link">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0" />
      <mass value="1.5" />
      <inertia ixx="0.000675" ixy="0" ixz="0" iyy="0.0153125" iyz="0" izz="0.0153125" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.035" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0.175 0 0" rpy="0 1.570796327 0" />
      <geometry>
        <cylinder radius="0.028" length="0.35" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.035" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.175 0 0" rpy="0 1.570796327 0" />
      <geometry>
        <cylinder radius="0.028" length="0.35" />
      </geometry>
    </collision>
  </link>
  <joint name="Elbow" type="revolute">
    <origin xyz="0.4 0 0" rpy="0 0 0" />
    <parent link="Shoulder_link" />
    <child link="Elbow_link" />
    <axis xyz="0 0 1" />
    <limit lower="-2.35619449" upper="2.35619449" effort="25" velocity="1.047197551" />
    <dynamics damping="0" friction="0" />
  </joint>
  <link name="Wrist_link">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0" />
      <mass value="0.5" />
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.0016667" iyz="0" izz="0.0016667" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.035" />
      </geometry>
      <material name="arm" />
    </visual>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.570796327 0" />
      <geometry>
        <cylinder radius="0.028" length="0.2" />
      </geometry>
      <material name="arm" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.035" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.1 0 0" rpy="0 1.570796327 0" />
      <geometry>
        <cylinder radius="0.028" length="0.2" />
      </geometry>
    </collision>
  </link>
  <joint name="Wrist" type="revolute">
    <origin xyz="0.35 0 0" rpy="0 0 0" />
    <parent link="Elbow_link" />
    <child link="Wrist_link" />
    <axis xyz="0 0 1" />
    <limit lower="-2.35619449" upper="2.35619449" effort="10" velocity="1.047197551" />
    <dynamics damping="0" friction="0" />
  </joint>
  <link name="armTool">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.0001" />
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="1e-09" />
    </inertial>
  </link>
  <joint name="armTool_joint" type="fixed">
    <origin xyz="0.2 0 0" rpy="0 0 0" />
    <parent link="Wrist_link" />
    <child link="armTool" />
  </joint>
</robot>
