# CLEAN (thesis ch. 7.3.1 / 7.4.1): a coloured marker held in the left hand; the tracked
# feature is its X Y Z in the root frame.
robot: teo
objects:
  - name: marker
    shape: sphere
    size: [0.025]
    colour: [255, 220, 0]
    grip: [0.0, 0.0, 0.03]   # 3 cm out of the hand along the tool's z (approach) axis
    attached_to: leftArm
camera:
  # the head Xtion panned left and tilted down onto the circle the left hand wipes round
  yaw_deg: 28
  pitch_deg: 17
