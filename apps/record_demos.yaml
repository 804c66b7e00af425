# Demonstrations recorded in simulation (thesis ch. 7.1–7.3): TEO's head camera watches a
# scripted person move a marker; the tracker turns frames into features, the recorder writes one
# YARP datadumper folder per repetition, and the demonstrator ends the app when all are done.
#   cgda run apps/record_demos.yaml
#   cgda learn demos/clean/*/tracker/marker/features/data.log --name clean --library actions
# A run owns its folder: a second run refuses a `demos` holding the first's demonstrations (give
# recorder.dir=other, or recorder.append=true to number on after them); a demonstration cut short
# (Ctrl-C, a crash) is marked incomplete and `cgda learn` skips it, naming it.
# The marker's actions happen where TEO's left arm reaches, so what is recorded TEO can redo.
# The recorder files each repetition under the action the demonstrator shows.
# For ROTATE (a blue bar turned about the camera's axis; features X Y Z in mm and angle in deg):
# demonstrator action rotate, tracker config modules/camera_tracker/configs/rotate.yaml, recorder
# key tracker/bar/features, tracker ready key tracker/bar/features.
# The thesis's experiments have their own apps: apps/thesis_blocks.yaml (7.1, the block task) and
# apps/thesis_recognition.yaml (7.2, MOVE ROTATE CLEAN PAINT).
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
    ready: {timeout: 30}          # a busy machine starts a Python module slowly
    parameters: {key: tracker/marker/features, dir: demos, action: clean}
    stop_timeout: 3
  - id: demonstrator
    module: demonstrator
    needs: [sim, tracker, recorder]
    ready: {timeout: 30}
    parameters: {action: clean, count: 5, duration: 5.0}
    stop_timeout: 3
