# TEO, the UC3M humanoid, with a fixed trunk and both 6-DoF arms carrying Lacquey fetch hands.
#
# Units: degrees, metres, kilograms, seconds. Root frame: the waist (x forward, y left, z up),
# the base frame of TEO's fixed-trunk arm kinematics.
#
# Sources (roboticslab-uc3m): kinematics from teo-configuration-files
# contexts/kinematics/teo-fixedTrunk-{left,right}Arm-fetch.ini (H0, DH rows with their point
# masses, HN of the Lacquey fetch tool); limits, CAN ids, reverse flags and hardware names from
# robots/teo/nodes/idN-ipos.ini and hardware/{drivers,motors,gearboxes,encoders}/*.ini; bodies
# from teo-developer-manual docs/csv/dynamic_info_relative.csv, its offsets added to the
# teo-gazebo-models link origins, with the wrist moved to the DH forearm length (0.215 m, the
# Gazebo model uses 0.202 m).
#
# Friction defaults are the thesis's symmetric joint friction (Morante 2016, eq. 7.5), identified
# on the left shoulder: 0.7 A Coulomb and 0.001 A per deg/s viscous, in motor current, taken to the
# joint side with that experiment's k = 0.0706 N·m/A and gearbox 160:
#   coulomb = 0.7 · 0.0706 · 160 = 7.907 N·m;  viscous = 0.001 · 0.0706 · 160 · 180/π = 0.6472 N·m·s/rad.

name: teo
description: UC3M humanoid TEO, fixed trunk, both arms (YARP parts leftArm, rightArm)

# Welded bodies; the first is the root. Poses are in the root frame. Centres of mass are
# in the root frame, inertias [ixx, iyy, izz, ixy, ixz, iyz] about the centre of mass in root axes.
bodies:
  - name: RootWaist
    mass: 2.5
    com: [-0.010985, -0.000323, 0.033148]
    inertia: [0.038530767, 0.017354343, 0.053231634, -0.000000135, 0.000238121, 0.0]
    shapes:
      - {box: [0.20, 0.34, 0.12], at: [0.0, 0.0, 0.03]}
  - name: Trunk                      # AxialTrunk and FrontalTrunk held at 0
    parent: RootWaist
    pose: [0.0, 0.0, 0.1932]
    mass: 15.23545                   # AxialWaist 1 + FrontalWaist 14.23545
    com: [0.030673, -0.007423, 0.398148]  # both links combined (parallel-axis theorem)
    inertia: [0.391274, 0.182177171, 0.26603445, 0.000391155, 0.004007012, 0.00245431]
    shapes:
      - {box: [0.24, 0.40, 0.38], at: [0.0, 0.0, 0.38]}
  - name: Head                       # AxialNeck and FrontalNeck held at 0
    parent: Trunk
    pose: [0.0, 0.0, 0.6282]
    mass: 3.0                        # AxialNeck 1 + FrontalNeck 2
    com: [-0.001719, 0.000007, 0.679485]  # both links combined (parallel-axis theorem)
    inertia: [0.022502373, 0.023234397, 0.011937766, -0.000000558, 0.000358245, 0.000026912]
    shapes:
      - {cylinder: [0.04, 0.07], at: [0.0, 0.0, 0.6457]}
      - {box: [0.15, 0.18, 0.17], at: [-0.12, 0.0, 0.745]}   # kept behind the camera so it never fills the view
  - name: xtion                      # RGB-D camera optical frame (z forward, x right, y down), teo-fixedTrunk-depth.ini
    parent: Head
    pose:
      - [0.0, 0.0, 1.0, -0.044]
      - [-1.0, 0.0, 0.0, 0.0]
      - [0.0, -1.0, 0.0, 0.720442]
      - [0.0, 0.0, 0.0, 1.0]

parts:
  leftArm:
    parent: Trunk
    link_radius: 0.045
    base:                            # H0
      - [0.0, 1.0, 0.0, 0.0]
      - [0.0, 0.0, 1.0, 0.3469]
      - [1.0, 0.0, 0.0, 0.4982]
      - [0.0, 0.0, 0.0, 1.0]
    tool:                            # HN, Lacquey fetch tool frame
      - [0.0, 0.0, -1.0, -0.0975]
      - [-1.0, 0.0, 0.0, 0.0]
      - [0.0, 1.0, 0.0, 0.0]
      - [0.0, 0.0, 0.0, 1.0]
    joint_defaults:
      max_velocity: 50.0             # common-ipos.ini maxVel
      friction: {coulomb: 7.907, viscous: 0.6472}
      drive: {encoder_pulses: 4096, sampling_period: 0.001}   # cui-amt20, iPOS samplingPeriod
    joints:
      - name: FrontalLeftShoulder
        limits: [-96.8, 113.2]
        dh: {offset: 0.0, d: 0.0, a: 0.0, alpha: -90.0, mass: 0.0}
        drive: {can_id: 21, absolute_encoder_id: 121, gear_ratio: 160.0, reverse: false, peak_current: 10.0, torque_constant: 0.0533}
        body:
          mass: 2.0
          com: [-0.002272, 0.319106, 0.506365]
          inertia: [0.004226791, 0.00212734, 0.00409322, -0.0000855, -0.0000117, 0.000280493]
      - name: SagittalLeftShoulder
        limits: [-23.9, 76.5]
        dh: {offset: -90.0, d: 0.0, a: 0.0, alpha: -90.0, mass: 0.0}
        drive: {can_id: 22, absolute_encoder_id: 122, gear_ratio: 160.0, reverse: false, peak_current: 10.0, torque_constant: 0.0533}
        body:
          mass: 1.0
          com: [-0.008047, 0.351857, 0.470581]
          inertia: [0.001610921, 0.002187768, 0.001173531, 0.000069, -0.000214885, -0.000163004]
      - name: AxialLeftShoulder
        limits: [-51.6, 84.1]
        dh: {offset: -90.0, d: -0.32901, a: 0.0, alpha: -90.0, mass: 1.750625}
        drive: {can_id: 23, absolute_encoder_id: 123, gear_ratio: 100.0, reverse: true, peak_current: 10.0, torque_constant: 0.101}
        body:
          mass: 1.0
          com: [-0.000172, 0.347169, 0.269849]
          inertia: [0.006925108, 0.006741634, 0.000611796, 0.0, 0.0, 0.0000397]
      - name: FrontalLeftElbow
        limits: [-101.1, 96.8]
        dh: {offset: 0.0, d: 0.0, a: 0.0, alpha: 90.0, mass: 0.0}
        drive: {can_id: 24, absolute_encoder_id: 124, gear_ratio: 160.0, reverse: false, peak_current: 10.0, torque_constant: 0.0533}
        body:
          mass: 1.0
          com: [0.000287, 0.346804, 0.116015]
          inertia: [0.002590029, 0.00262307, 0.000446024, 0.0, 0.0, 0.0]
      - name: AxialLeftWrist
        limits: [-101.3, 76.4]
        dh: {offset: 0.0, d: -0.215, a: 0.0, alpha: -90.0, mass: 2.396}
        drive: {can_id: 25, absolute_encoder_id: 125, gear_ratio: 100.0, reverse: true, peak_current: 10.0, torque_constant: 0.101}
        body:
          mass: 0.63149
          com: [-0.001151, 0.347523, -0.02117]
          inertia: [0.000701463, 0.000612806, 0.000326949, -0.0000105, -0.0000109, 0.0000115]
      - name: FrontalLeftWrist
        limits: [-113.3, 61.3]
        dh: {offset: -90.0, d: 0.0, a: -0.09, alpha: 0.0, mass: 0.300}
        drive: {can_id: 26, absolute_encoder_id: 126, gear_ratio: 100.0, reverse: false, peak_current: 3.2, torque_constant: 0.0706}
        body:
          mass: 1.17
          com: [-0.002314, 0.34699, -0.154445]
          inertia: [0.005330647, 0.005345282, 0.000882489, 0.000000128, 0.000100487, -0.00000807]

  rightArm:
    parent: Trunk
    link_radius: 0.045
    base:                            # H0, mirrored in y
      - [0.0, 1.0, 0.0, 0.0]
      - [0.0, 0.0, 1.0, -0.3469]
      - [1.0, 0.0, 0.0, 0.4982]
      - [0.0, 0.0, 0.0, 1.0]
    tool:                            # HN, Lacquey fetch tool frame
      - [0.0, 0.0, -1.0, -0.0975]
      - [-1.0, 0.0, 0.0, 0.0]
      - [0.0, 1.0, 0.0, 0.0]
      - [0.0, 0.0, 0.0, 1.0]
    joint_defaults:
      max_velocity: 50.0
      friction: {coulomb: 7.907, viscous: 0.6472}
      drive: {encoder_pulses: 4096, sampling_period: 0.001}
    joints:
      - name: FrontalRightShoulder
        limits: [-98.1, 106.0]
        dh: {offset: 0.0, d: 0.0, a: 0.0, alpha: -90.0, mass: 0.0}
        drive: {can_id: 15, absolute_encoder_id: 115, gear_ratio: 160.0, reverse: true, peak_current: 10.0, torque_constant: 0.0533}
        body:
          mass: 2.0
          com: [-0.002267, -0.319084, 0.506656]
          inertia: [0.004226791, 0.002127281, 0.004093161, 0.0000844, -0.0000117, -0.000280493]
      - name: SagittalRightShoulder
        limits: [-75.5, 22.4]
        dh: {offset: -90.0, d: 0.0, a: 0.0, alpha: -90.0, mass: 0.0}
        drive: {can_id: 16, absolute_encoder_id: 116, gear_ratio: 160.0, reverse: false, peak_current: 10.0, torque_constant: 0.0533}
        body:
          mass: 1.0
          com: [-0.008472, -0.351746, 0.470879]
          inertia: [0.001610932, 0.002187776, 0.001173533, -0.000069, -0.000214886, -0.000069]
      - name: AxialRightShoulder
        limits: [-80.1, 57.0]
        dh: {offset: -90.0, d: -0.32901, a: 0.0, alpha: -90.0, mass: 1.750625}
        drive: {can_id: 17, absolute_encoder_id: 117, gear_ratio: 100.0, reverse: true, peak_current: 10.0, torque_constant: 0.0533}
        body:
          mass: 1.0
          com: [0.000347, -0.346675, 0.276582]
          inertia: [0.006925108, 0.006741634, 0.000611796, 0.0, 0.0, -0.0000397]
      - name: FrontalRightElbow
        limits: [-99.6, 98.4]
        dh: {offset: 0.0, d: 0.0, a: 0.0, alpha: 90.0, mass: 0.0}
        drive: {can_id: 18, absolute_encoder_id: 118, gear_ratio: 160.0, reverse: true, peak_current: 10.0, torque_constant: 0.0533}
        body:
          mass: 1.0
          com: [0.000237, -0.34696, 0.11922]
          inertia: [0.002590029, 0.00262307, 0.000446024, 0.0, 0.0, 0.0]
      - name: AxialRightWrist
        limits: [-80.4, 99.6]
        dh: {offset: 0.0, d: -0.215, a: 0.0, alpha: -90.0, mass: 2.396}
        drive: {can_id: 19, absolute_encoder_id: 119, gear_ratio: 100.0, reverse: true, peak_current: 10.0, torque_constant: 0.101}
        body:
          mass: 0.63149
          com: [-0.001151, -0.346317, -0.02117]
          inertia: [0.000701463, 0.000612806, 0.000326949, -0.0000105, -0.0000109, 0.0000115]
      - name: FrontalRightWrist
        limits: [-115.1, 44.7]
        dh: {offset: -90.0, d: 0.0, a: -0.09, alpha: 0.0, mass: 0.300}
        drive: {can_id: 20, absolute_encoder_id: 120, gear_ratio: 100.0, reverse: true, peak_current: 3.2, torque_constant: 0.0706}
        body:
          mass: 1.17
          com: [-0.002314, -0.34685, -0.154445]
          inertia: [0.005329957, 0.005345282, 0.000883179, 0.000000102, 0.000114751, -0.00000807]
