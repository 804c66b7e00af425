# CLEAN (apps/scenes/clean.yaml): the yellow marker in TEO's left hand, seen by the head Xtion
# panned 28° left and tilted 17° down onto the circle. Features: X Y Z in mm, root frame.
camera: {width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5, depth: true}
# root ← optical frame of the head camera at TEO's zero pose, metres, as the simulator places it
# (tests/sim/test_camera.py checks these numbers against the simulator's camera pose)
extrinsics:
  - [0.469471562605, -0.258148893129, 0.844366982349, -0.044]
  - [-0.882947592955, -0.137260201078, 0.448957888108, 0.0]
  - [0.0, -0.95630475591, -0.292371704896, 0.720442]
  - [0.0, 0.0, 0.0, 1.0]
objects:
  - name: marker
    colour:
      hsv: [{lo: [20, 150, 150], hi: [35, 255, 255]}]
    # a 25 mm sphere: the median depth of its seen half is √½ r ≈ 18 mm in front of its centre
    depth_offset: 18
    features: [X, Y, Z]
