# ROTATE (thesis ch. 7.2): the blue bar of modules/demonstrator/scenes/demos.yaml turned in front
# of TEO's head Xtion (tilted 25° down). Features: X Y Z in mm (root frame) and the bar's angle on
# screen (deg, counter-clockwise from the image's +u axis, in (-90, 90]).
camera: {width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5, depth: true}
# root ← optical frame of the head camera at TEO's zero pose, metres
extrinsics:
  - [0.0, -0.422618261741, 0.906307787037, -0.044]
  - [-1.0, 0.0, 0.0, 0.0]
  - [0.0, -0.906307787037, -0.422618261741, 0.720442]
  - [0.0, 0.0, 0.0, 1.0]
objects:
  - name: bar
    colour:
      hsv: [{lo: [100, 150, 150], hi: [125, 255, 255]}]
    depth_offset: 10      # the face it turns towards the camera is 1 cm in front of its centre
    features: [X, Y, Z, angle]
