# PAINT as apps/scenes/paint_wall.yaml, with the wall 17 cm lower: there, square 12 (top row,
# furthest right) is 0.145 m from anything the marker in TEO's right hand can reach, beyond the
# 0.12 m paint radius; here every square is within reach of joints 0, 1 and 3.
robot: teo
wall:
  origin: [0.6, -0.8, 0.15]   # centre of square 0: bottom row, column furthest to the right
  rows: 4
  cols: 4
  square: 0.2
  paint_radius: 0.12
  colour: [200, 200, 200]
  painted_colour: [0, 0, 255]
objects:
  - name: marker
    shape: sphere
    size: [0.025]
    colour: [255, 220, 0]
    grip: [0.0, 0.0, 0.03]   # 3 cm out of the hand along the tool's z (approach) axis
    attached_to: rightArm
