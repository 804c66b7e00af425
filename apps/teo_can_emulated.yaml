# The controller manager on TEO's CAN layer without hardware: emulated Technosoft iPOS drives
# (CiA 402, SDO, heartbeat, TPDO3 on SYNC every 20 ms) on python-can virtual buses inside the
# controller manager's process, one bus per arm. The keys are the real robot's (`teo`), so the
# same console commands work as on TEO:
#   cgda run apps/teo_can_emulated.yaml     then:   cgda console teo/leftArm -c "get encs"
# On the robot, replace `emulate: true` by `interface: socketcan` and
# `channel: [leftArm=can3, rightArm=can2]`.
name: teo_can_emulated
description: controller manager over emulated iPOS drives on virtual CAN buses
prefix: teo
zenoh:
  listen: tcp/127.0.0.1:7447
modules:
  - id: controller_manager
    module: controller_manager
    parameters: {backend: can, emulate: true, parts: [leftArm, rightArm]}
    ready:
      keys: [teo/leftArm/state, teo/rightArm/state]
      queryables: [teo/leftArm/rpc, teo/rightArm/rpc, teo/leftArm/CartesianControl/rpc,
                   teo/rightArm/CartesianControl/rpc]
      timeout: 30
    restart: on-failure
    stop_timeout: 3
