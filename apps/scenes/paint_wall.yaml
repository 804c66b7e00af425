# PAINT (thesis ch. 7.3.2 / 7.4.2): a 4×4 wall of 0.2 m squares in front of TEO's right arm.
# A square turns painted when the right tool point, or the marker it holds, comes within
# 0.12 m of the square's centre. Positions are in TEO's root (waist) frame, metres.
#
# Placement: the lab model's grid (x = 0.6 m, y from −0.8 m, z ∈ {0.32 … 0.92} m) taken
# literally in this root frame leaves the top-right squares out of the right arm's reach
# (square 12's centre 0.18 m from the closest tool point, 0.15 m from the marker's). Here the
# lab's y columns and 0.2 m pitch are kept, the wall is 0.1 m nearer (x = 0.5 m) and its rows
# are centred on the right shoulder's height (z 0.18 … 0.78 m around 0.48 m; the shoulder is
# at 0.498 m). IK then puts the marker on every centre (the tool point within 0.03 m), and
# within 0.04 m of every centre with only joints 0, 1 and 3 moving (the others at zero):
# tests/sim/test_scene.py checks each square.
robot: teo
wall:
  origin: [0.5, -0.8, 0.18]   # centre of square 0: bottom row, column furthest to the right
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
camera:
  # a camera standing in the room behind the robot, at the wall's centre height and facing it:
  # the head Xtion (0.54 m from the wall, 63° × 49° field of view) cannot see the 0.8 m wall whole,
  # and a view square-on to the wall makes every painted square the same number of pixels,
  # so the painted share of pixels is the painted share of the wall
  position: [-1.1, -0.5, 0.48]
