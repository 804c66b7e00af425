# Thesis 7.2, recognition through the camera: a scripted person shows MOVE, ROTATE, CLEAN and
# PAINT in front of TEO, 7 repetitions each; one tracker follows the object in use (the marker,
# or the bar for ROTATE; the other is put away) with the features of Table 7.2, and the recorder
# writes demos/<action>/<NNN>/tracker/held/features/. Then 6 repetitions generalize each action
# and the 7th is the query, generalized with 0.25 s intervals (`shared.scripted.RECOGNITION_PERIOD`:
# 1 s ones average PAINT's presses away):
#   cgda learn demos/move/00[1-6]/tracker/held/features/data.log --name MOVE --library actions --no-select --period 0.25
#   cgda recognize demos/*/007/tracker/held/features/data.log --library actions
# Smaller: the demonstrator's count and duration (5 repetitions of 3 s still give every query ≥ 10×).
name: thesis_recognition
description: MOVE, ROTATE, CLEAN and PAINT recorded through the simulated camera, 7 repetitions each (thesis 7.2)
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
    parameters: {tracker: modules/camera_tracker/configs/recognition.yaml}
    ready:
      keys: [tracker/held/features]
      timeout: 20
    restart: on-failure
    stop_timeout: 3
  - id: recorder
    module: recorder
    needs: [tracker]
    ready: {timeout: 30}          # a busy machine starts a Python module slowly
    parameters: {key: tracker/held/features, dir: demos}
    stop_timeout: 3
  - id: demonstrator
    module: demonstrator
    needs: [sim, tracker, recorder]
    ready: {timeout: 30}
    parameters: {action: [move, rotate, clean, paint], count: 7, duration: 8.0,
                 paced-by: tracker/held/features}   # a stalled frame pauses the motion, not skips it
    stop_timeout: 3
