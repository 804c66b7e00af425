# The yellow marker of CLEAN / MOVE / PAINT, seen by TEO's head Xtion tilted 25° down
# (the scene modules/demonstrator/scenes/demos.yaml). Features: X Y Z in mm, root frame.
camera: {width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5, depth: true}
# root ← optical frame of the head camera at TEO's zero pose, metres
extrinsics:
  - [0.0, -0.422618261741, 0.906307787037, -0.044]
  - [-1.0, 0.0, 0.0, 0.0]
  - [0.0, -0.906307787037, -0.422618261741, 0.720442]
  - [0.0, 0.0, 0.0, 1.0]
objects:
  - name: marker
    colour:
      hsv: [{lo: [20, 150, 150], hi: [35, 255, 255]}]
    depth_offset: 21      # a 30 mm sphere: its median seen depth is ~0.7 r in front of its centre
    features: [X, Y, Z]
