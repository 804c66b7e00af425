# PAINT (thesis ch. 7.3.2 / 7.4.2): a 4×4 wall of 0.2 m squares in front of TEO's right arm.
# A square turns painted when the right tool point, or the marker it holds, comes within
# 0.12 m of the square's centre. Positions are in TEO's root (waist) frame, metres.
robot: teo
wall:
  origin: [0.6, -0.8, 0.32]   # centre of square 0: bottom row, column furthest to the right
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
