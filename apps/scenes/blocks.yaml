# Block moving (thesis ch. 7.1): a red and a green block in front of TEO; features are their
# centroids. Blocks are moved by `attach OBJ PART` / `detach OBJ` or `set pose OBJ x y z [roll pitch yaw]`.
robot: teo
objects:
  - name: red
    shape: box
    size: [0.06, 0.06, 0.06]
    colour: [220, 0, 0]
    position: [0.45, 0.15, 0.1]
  - name: green
    shape: box
    size: [0.06, 0.06, 0.06]
    colour: [0, 200, 0]
    position: [0.45, -0.15, 0.1]
camera:
  pitch_deg: 50              # the head nodded down so both blocks on the table are in view
