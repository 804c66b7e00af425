# Demonstrations in front of TEO (thesis ch. 7.1–7.2): a yellow marker a person moves by hand
# (CLEAN, MOVE, PAINT) and the red and green blocks of the block-moving task on a table below.
# The head camera is tilted 25° down so the hand-held marker and the table are both in view.
# Positions are in TEO's root frame (metres); the demonstrator moves the objects over RPC.
robot: teo
objects:
  - name: marker
    shape: sphere
    size: [0.03]
    colour: [255, 220, 0]
    position: [0.6, 0.0, 0.45]
  - name: red
    shape: box
    size: [0.06, 0.06, 0.06]
    colour: [220, 0, 0]
    position: [0.55, 0.12, 0.25]
  - name: green
    shape: box
    size: [0.06, 0.06, 0.06]
    colour: [0, 200, 0]
    position: [0.55, -0.15, 0.25]
camera:
  pitch_deg: 25
