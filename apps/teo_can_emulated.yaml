# The controller manager on TEO's CAN layer without hardware: emulated Technosoft iPOS drives and
# CUI absolute encoders (CiA 402, SDO, heartbeats both ways, TPDO3 on SYNC every 20 ms) in a
# process of their own, one CAN bus per arm carried over Zenoh (keys teo/can/leftArm and
# teo/can/rightArm). The drives outlive the controller manager: restarting it does not move the
# arm, and a controller that dies mid-move stops the drives (heartbeat consumer). The keys are
# the real robot's (`teo`), so the same console commands work as on TEO:
#   cgda run apps/teo_can_emulated.yaml     then:   cgda console teo/leftArm -c "get encs"
#   cgda console can_drives -c "fault 21 over-current"      (faults: cgda console can_drives -c faults)
# On the robot, drop the can_drives module and give the controller manager
# `interface: socketcan` and `channel: [leftArm=can3, rightArm=can2]`.
name: teo_can_emulated
description: controller manager over emulated iPOS drives in their own process, CAN over Zenoh
prefix: teo
zenoh:
  listen: tcp/127.0.0.1:7447
modules:
  - id: can_drives
    module: can_drives
    parameters: {parts: [leftArm, rightArm]}
    ready:
      queryables: [can_drives/rpc]
      timeout: 30
    restart: on-failure
    stop_timeout: 3
  - id: controller_manager
    module: controller_manager
    needs: [can_drives]
    parameters: {backend: can, interface: zenoh, channel: [leftArm=leftArm, rightArm=rightArm],
                 parts: [leftArm, rightArm]}
    ready:
      keys: [teo/leftArm/state, teo/rightArm/state]
      queryables: [teo/leftArm/rpc, teo/rightArm/rpc, teo/leftArm/CartesianControl/rpc,
                   teo/rightArm/CartesianControl/rpc]
      timeout: 30
    restart: on-failure
    stop_timeout: 3
