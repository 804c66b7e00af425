# Demonstrations in front of TEO (thesis ch. 7.1–7.2): a yellow marker a person moves by hand
# (CLEAN, MOVE, PAINT), a blue bar they turn (ROTATE), and the red and green blocks of the
# block-moving task on a table below. The marker's actions happen where TEO's left arm reaches,
# the bar is turned where the right arm does. The head camera is tilted 25° down so the
# hand-held objects and the table are all in view.
# Positions are in TEO's root frame (metres); the demonstrator moves the objects over RPC.
robot: teo
objects:
  - name: marker
    shape: sphere
    size: [0.03]
    colour: [255, 220, 0]
    position: [0.66, 0.2, 0.42]
  - name: bar
    shape: box
    size: [0.02, 0.16, 0.04]     # 16 cm long across the image, its 16 × 4 cm face towards the camera when turned
    colour: [40, 40, 255]   # blue with G ≈ R, so the block task's greenMinusRed ignores it
    position: [0.66, -0.2, 0.42]
  - name: red
    shape: box
    size: [0.06, 0.06, 0.06]
    colour: [220, 0, 0]
    position: [0.64, 0.04, 0.2]
  - name: green
    shape: box
    size: [0.06, 0.06, 0.06]
    colour: [0, 200, 0]
    position: [0.81, 0.21, 0.2]
camera:
  pitch_deg: 25
