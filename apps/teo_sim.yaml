# TEO in the DART simulator with the controller manager serving both arms' control boards and
# Cartesian servers on top of the simulator's hardware keys. Drive an arm from a console:
#   cgda run apps/teo_sim.yaml          then, in another terminal:
#   cgda console teoSim/leftArm                        get encs | set pos 0 10 | set icmd cmod 0 vel | …
#   cgda console teoSim/leftArm/CartesianControl       stat | movj x y z rx ry rz | wait
name: teo_sim
description: simulated TEO with joint and Cartesian control of both arms
prefix: teoSim
zenoh:
  listen: tcp/127.0.0.1:7447
modules:
  - id: sim
    module: dart_sim
    parameters: {scene: paint_wall, no-camera: true}
    ready:
      keys: [teoSim/hw/leftArm/state, teoSim/hw/rightArm/state]
      timeout: 30
    restart: on-failure
    max_restarts: 3
    stop_timeout: 3
  - id: controller_manager
    module: controller_manager
    needs: [sim]
    parameters: {backend: sim, parts: [leftArm, rightArm]}
    ready:
      keys: [teoSim/leftArm/state, teoSim/rightArm/state]
      queryables: [teoSim/leftArm/rpc, teoSim/rightArm/rpc, teoSim/leftArm/CartesianControl/rpc,
                   teoSim/rightArm/CartesianControl/rpc]
      timeout: 30
    restart: on-failure
    stop_timeout: 3
