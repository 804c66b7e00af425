# The example app of the README's "Writing a module": TEO's left arm in the DART simulator under
# its control board, watched by modules/joint_monitor (the module to copy).
#   cgda run apps/example.yaml          then, in another terminal:
#   cgda console teoSim/leftArm -c "set pos 0 20"     move the shoulder
#   cgda echo teoSim/leftArm/speed                    the monitor's derived key
#   cgda console joint_monitor -c peak                its RPC word
name: example
description: the simulated left arm, its control board and the example joint monitor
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
    stop_timeout: 3
  - id: controller_manager
    module: controller_manager
    needs: [sim]
    parameters: {backend: sim, parts: [leftArm], no-cartesian: true}
    ready:
      keys: [teoSim/leftArm/state]
      queryables: [teoSim/leftArm/rpc]
      timeout: 30
    stop_timeout: 3
  - id: joint_monitor
    module: joint_monitor
    needs: [controller_manager]
    parameters: {part: leftArm}
    ready:
      keys: [teoSim/leftArm/speed]
      timeout: 10
    stop_timeout: 3
