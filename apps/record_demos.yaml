# Demonstrations recorded in simulation (thesis ch. 7.1–7.3): TEO's head camera watches a
# scripted person move a marker; the tracker turns frames into features, the recorder writes one
# YARP datadumper folder per repetition, and the demonstrator ends the app when all are done.
#   cgda run apps/record_demos.yaml
#   cgda learn demos/clean/*/tracker/marker/features/data.log --name clean --library actions
# The marker's actions happen where TEO's left arm reaches, so what is recorded TEO can redo.
# For ROTATE (a blue bar turned about the camera's axis; features x y z in mm and angle in deg):
# demonstrator action rotate, tracker config modules/camera_tracker/configs/rotate.yaml, recorder
# key tracker/bar/features and action rotate, tracker ready key tracker/bar/features.
# For the block task: demonstrator action blocks, tracker config blocks.yaml, recorder key
# tracker/blocks/features (13 features per sample).
name: record_demos
description: simulator + camera tracker + recorder + scripted demonstrator; leaves N demonstration files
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
    parameters: {tracker: modules/camera_tracker/configs/marker.yaml}
    ready:
      keys: [tracker/marker/features]
      timeout: 20
    restart: on-failure
    stop_timeout: 3
  - id: recorder
    module: recorder
    needs: [tracker]
    parameters: {key: tracker/marker/features, dir: demos, action: clean}
    stop_timeout: 3
  - id: demonstrator
    module: demonstrator
    needs: [sim, tracker, recorder]
    parameters: {action: clean, count: 5, duration: 5.0}
    stop_timeout: 3
