# PAINT on the 16-square wall of apps/scenes/paint_wall.yaml, seen by the scene's camera (standing
# behind the robot, square-on to the wall): the features of the planner's PAINT action,
#   painted                  % of the wall's pixels in the painted colour (surface `wall`)
#   painted_Y, painted_Z     the painted region's centroid, mm in the robot's root frame
camera: {width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5, depth: true}
# root ← optical frame of the scene's camera, metres, as the simulator places it
# (tests/sim/test_camera.py checks these numbers against the simulator's camera pose)
extrinsics:
  - [0.0, 0.0, 1.0, -1.1]
  - [-1.0, 0.0, 0.0, -0.5]
  - [0.0, -1.0, 0.0, 0.48]
  - [0.0, 0.0, 0.0, 1.0]
surfaces:
  - name: wall
    # the wall's outline in the image with 2 cm to spare (its corners projected through the camera)
    region: [[181, 101], [458, 101], [458, 378], [181, 378]]
    bare: {hsv: [{lo: [0, 0, 180], hi: [180, 12, 220]}]}       # the wall's grey (200, 200, 200)
    paint: {hsv: [{lo: [110, 200, 200], hi: [130, 255, 255]}]}  # the painted blue (0, 0, 255)
objects:
  - name: paint
    colour: {hsv: [{lo: [110, 200, 200], hi: [130, 255, 255]}]}
    merge: true           # one region of every painted piece, also when the arm cuts it in two
    min_area: 50
    features: [Y, Z]
derived:
  - name: painted_region
    features:
      - {name: painted_Y, op: value, a: paint.Y}
      - {name: painted_Z, op: value, a: paint.Z}
