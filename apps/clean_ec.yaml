# CLEAN by individual evolution (thesis 7.3.1): the marker in TEO's left hand once round a circle
# of 30 cm diameter in the frontal plane, features X Y Z (mm, root frame).
#   cgda run apps/clean_ec.yaml
# Scripted demonstrations (six circles and a wrong one, a smaller half circle) are learned (DMF →
# generalization); each point is evolved alone (CMA-ES, joints 0, 1, 3) in kinematic rollouts until
# it is within 12 mm;
# the winner is streamed through the controller manager to the dynamic simulation while the camera
# tracker measures the marker's X Y Z on the head camera's images. Exit code 0: every point,
# simulated and performed, within ε = 20 mm. The report folder is printed at the end.
name: clean_ec
description: CLEAN, a 30 cm circle, by individual evolution on the simulated TEO
prefix: teoSim
zenoh:
  listen: tcp/127.0.0.1:7447
main: planner
modules:
  - id: sim
    module: dart_sim
    parameters: {scene: clean}
    ready: {keys: [teoSim/hw/leftArm/state], timeout: 30}
    stop_timeout: 3
  - id: tracker
    module: camera_tracker
    needs: [sim]
    parameters: {tracker: modules/camera_tracker/configs/clean.yaml, debug-every: 0}
    ready: {keys: [tracker/marker/features], timeout: 30}
    stop_timeout: 3
  - id: control
    module: controller_manager
    needs: [sim]
    parameters: {backend: sim, parts: [leftArm], no-cartesian: true}
    ready: {keys: [teoSim/leftArm/state], queryables: [teoSim/leftArm/rpc], timeout: 30}
    stop_timeout: 3
  - id: planner
    module: cgda_planner
    needs: [sim, control, tracker]
    spawn: early                # imports while its needs start (modules/supervisor/gate.py)
    parameters:
      scene: clean
      library: runs/library
      runs: runs
      demos: clean
      centre: [633, 533, 456]
      execute: CLEAN
      set: [strategy=individual, optimizer=cmaes, arm=leftArm, "joints=[0,1,3]", seed=0, epsilon=12, tolerance=20, warm_start=true,
            segment=0.5]
      exit: true
    ready: {timeout: 30}
    restart: on-abnormal        # killed (SIGKILL, OOM): started again, it resumes from its checkpoint; a job's
    max_restarts: 3             # own exit code (0 met, 3 not met, 1 failed) is the app's result, not restarted
    restart_window: 600
    stop_timeout: 10
