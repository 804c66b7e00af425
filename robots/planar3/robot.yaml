# A 3-DoF planar arm on a pedestal, for transferring actions to a robot of another shape.
#
# Units: degrees, metres, kilograms, seconds. Root frame: the pedestal's foot (x forward,
# y left, z up). The arm moves in the vertical x-z plane: all three axes point along −y,
# so positive angles lift the arm, and at q = 0 it points straight forward.
# Links are uniform rods (inertia m·L²/12 across, m·r²/2 along, r = 0.03 m), no friction.
# Bodies give centres of mass and inertia axes in the root frame at q = 0.

name: planar3
description: 3-DoF planar arm (0.40 + 0.35 + 0.20 m) moving in a vertical plane

bodies:
  - name: pedestal
    mass: 10.0
    com: [0.0, 0.0, 0.22]
    inertia: [0.1805, 0.1805, 0.0405, 0.0, 0.0, 0.0]
    shapes:
      - {box: [0.18, 0.18, 0.44], at: [0.0, 0.0, 0.22]}

parts:
  arm:
    link_radius: 0.035
    base:                            # H0: x forward, y up, z along −y, at the shoulder
      - [1.0, 0.0, 0.0, 0.0]
      - [0.0, 0.0, -1.0, 0.0]
      - [0.0, 1.0, 0.0, 0.5]
      - [0.0, 0.0, 0.0, 1.0]
    tool:                            # HN: the tool point is the end of the last link
      - [1.0, 0.0, 0.0, 0.0]
      - [0.0, 1.0, 0.0, 0.0]
      - [0.0, 0.0, 1.0, 0.0]
      - [0.0, 0.0, 0.0, 1.0]
    joint_defaults:
      max_velocity: 60.0
    joints:
      - name: Shoulder
        limits: [-90.0, 120.0]
        max_torque: 40.0
        dh: {offset: 0.0, d: 0.0, a: 0.40, alpha: 0.0}
        body:
          mass: 2.0
          com: [0.2, 0.0, 0.5]
          inertia: [0.0009, 0.026667, 0.026667, 0.0, 0.0, 0.0]
      - name: Elbow
        limits: [-135.0, 135.0]
        max_torque: 25.0
        dh: {offset: 0.0, d: 0.0, a: 0.35, alpha: 0.0}
        body:
          mass: 1.5
          com: [0.575, 0.0, 0.5]
          inertia: [0.000675, 0.0153125, 0.0153125, 0.0, 0.0, 0.0]
      - name: Wrist
        limits: [-135.0, 135.0]
        max_torque: 10.0
        dh: {offset: 0.0, d: 0.0, a: 0.20, alpha: 0.0}
        body:
          mass: 0.5
          com: [0.85, 0.0, 0.5]
          inertia: [0.000225, 0.0016667, 0.0016667, 0.0, 0.0, 0.0]
