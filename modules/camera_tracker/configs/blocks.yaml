# The block-moving task (thesis ch. 7.1): red and green blocks segmented with the lab's
# channel-difference algorithms, and the 13 features of the experiment in one group
# `blocks`: both centroids (mm, root frame), their differences, absolute differences, distance.
camera: {width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5, depth: true}
extrinsics:
  - [0.0, -0.422618261741, 0.906307787037, -0.044]
  - [-1.0, 0.0, 0.0, 0.0]
  - [0.0, -0.906307787037, -0.422618261741, 0.720442]
  - [0.0, 0.0, 0.0, 1.0]
objects:
  - name: red
    colour: {algorithm: redMinusGreen, threshold: 55}
    depth_offset: 30
    features: [X, Y, Z]
  - name: green
    colour: {algorithm: greenMinusRed, threshold: 55}
    depth_offset: 30
    features: [X, Y, Z]
derived:
  - name: blocks
    features:
      - {name: x1, op: value, a: red.X}
      - {name: y1, op: value, a: red.Y}
      - {name: z1, op: value, a: red.Z}
      - {name: x2, op: value, a: green.X}
      - {name: y2, op: value, a: green.Y}
      - {name: z2, op: value, a: green.Z}
      - {name: x1-x2, op: diff, a: red.X, b: green.X}
      - {name: y1-y2, op: diff, a: red.Y, b: green.Y}
      - {name: z1-z2, op: diff, a: red.Z, b: green.Z}
      - {name: "|x1-x2|", op: absdiff, a: red.X, b: green.X}
      - {name: "|y1-y2|", op: absdiff, a: red.Y, b: green.Y}
      - {name: "|z1-z2|", op: absdiff, a: red.Z, b: green.Z}
      - {name: dist, op: distance, a: red, b: green}
