# Recognition (thesis 7.2): MOVE, CLEAN and PAINT move the yellow marker, ROTATE turns the blue bar
# of modules/demonstrator/scenes/demos.yaml, in front of TEO's head Xtion (tilted 25° down). One
# tracked object `held`, either colour: the demonstrator puts away what an action does not use, so
# every action is recorded on one key with the same features, those of Table 7.2: X Y Z (mm, root
# frame), area (px2), hue saturation value, angle on screen (deg).
camera: {width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5, depth: true}
# root ← optical frame of the head camera at TEO's zero pose, metres
extrinsics:
  - [0.0, -0.422618261741, 0.906307787037, -0.044]
  - [-1.0, 0.0, 0.0, 0.0]
  - [0.0, -0.906307787037, -0.422618261741, 0.720442]
  - [0.0, 0.0, 0.0, 1.0]
objects:
  - name: held
    colour:
      hsv:
        - {lo: [20, 150, 150], hi: [35, 255, 255]}     # the marker's yellow
        - {lo: [100, 150, 150], hi: [125, 255, 255]}   # the bar's blue
    depth_offset: 15      # between the marker's (21: a 30 mm sphere) and the bar's face (10)
    features: [X, Y, Z, area, hue, saturation, value, angle]
