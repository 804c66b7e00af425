# The smallest useful system: TEO in the DART simulator with the controller manager on top.
#   cgda run apps/demo_bus.yaml         then, in another terminal:
#   cgda ls                              live modules and their keys
#   cgda console teoSim/leftArm -c "get encs"
name: demo_bus
description: simulated TEO (hardware keys) and its control boards, ready to be driven from a console
prefix: teoSim
zenoh:
  listen: tcp/127.0.0.1:7447
modules:
  - id: sim
    module: dart_sim
    parameters: {scene: paint_wall, no-camera: true}
    ready:
      keys: [teoSim/hw/leftArm/state]
      timeout: 30
    restart: on-failure
    max_restarts: 3
    stop_timeout: 3
  - id: control
    module: controller_manager
    needs: [sim]
    parameters: {backend: sim}
    ready:
      keys: [teoSim/leftArm/state]
      queryables: [teoSim/leftArm/rpc]
      timeout: 20
    restart: on-failure
    stop_timeout: 3
