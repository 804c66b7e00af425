# Thesis 7.1, the block task through the camera: a scripted person brings the green block to the
# red one on the table in front of TEO, 10 times from the four diagonals in turn, the last 2 done
# wrong (the red block pushed away, the green one wandering); the head camera's tracker measures
# the 13 features of the experiment and the recorder writes one folder per demonstration.
#   cgda run apps/thesis_blocks.yaml
#   cgda select demos/blocks/*/tracker/blocks/features/data.log
# expected (thesis 7.1): demonstrations 9 and 10 discarded; features x2, y2, x1-x2, y1-y2 discarded.
# Smaller: the demonstrator's count and duration (e.g. duration 2.0; count stays 10 with bad 2).
name: thesis_blocks
description: the block task recorded through the simulated camera, 8 correct and 2 wrong demonstrations (thesis 7.1)
prefix: teoSim
zenoh:
  listen: tcp/127.0.0.1:7447
main: demonstrator
modules:
  - id: sim
    module: dart_sim
    parameters: {scene: modules/demonstrator/scenes/demos.yaml}
    ready:
      keys: [teoSim/xtion/depth]
      timeout: 30
    stop_timeout: 3
  - id: tracker
    module: camera_tracker
    needs: [sim]
    parameters: {tracker: modules/camera_tracker/configs/blocks.yaml}
    ready:
      keys: [tracker/blocks/features]
      timeout: 20
    restart: on-failure
    stop_timeout: 3
  - id: recorder
    module: recorder
    needs: [tracker]
    ready: {timeout: 30}          # a busy machine starts a Python module slowly
    parameters: {key: tracker/blocks/features, dir: demos, action: blocks}
    stop_timeout: 3
  - id: demonstrator
    module: demonstrator
    needs: [sim, tracker, recorder]
    ready: {timeout: 30}
    parameters: {action: blocks, count: 10, bad: 2, duration: 5.0}
    stop_timeout: 3
