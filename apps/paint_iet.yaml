# PAINT by incrementally evolved trajectories (thesis 7.3.2, Algorithm 1), the main job:
#   cgda run apps/paint_iet.yaml
# Scripted demonstrations (feature % painted and the painted region's centroid, one square per
# second, boustrophedon order, one wrong repetition) are written and learned (DMF → generalization);
# IET with CMA-ES evolves TEO's right arm (joints 0, 1, 3) in kinematic rollouts spread over two
# simulator processes; the winner is streamed through the controller manager to the dynamic
# simulation while the camera tracker measures % painted and the painted region's centroid on the
# simulator's camera images; the report (summary.json with the camera's errors, features.png,
# fitness.png, time_per_point.png) is written under runs/ and its folder printed.
# Exit code 0: every square painted in the demonstrated order.
name: paint_iet
description: PAINT, 16-square wall, by IET on the simulated TEO
prefix: teoSim
zenoh:
  listen: tcp/127.0.0.1:7447
main: planner
modules:
  - id: sim
    module: dart_sim
    parameters: {scene: apps/scenes/paint_wall.yaml}
    ready: {keys: [teoSim/hw/rightArm/state], timeout: 30}
    stop_timeout: 3
  - id: worker
    module: rollout_worker
    parameters: {scene: apps/scenes/paint_wall.yaml}
    ready: {queryables: [teoSim/rollout/worker], timeout: 30}
    stop_timeout: 3
  - id: tracker
    module: camera_tracker
    needs: [sim]
    parameters: {tracker: modules/camera_tracker/configs/paint_wall.yaml, debug-every: 0}
    ready: {keys: [tracker/wall/features], timeout: 30}
    stop_timeout: 3
  - id: control
    module: controller_manager
    needs: [sim]
    parameters: {backend: sim, parts: [rightArm], no-cartesian: true}
    ready: {keys: [teoSim/rightArm/state], queryables: [teoSim/rightArm/rpc], timeout: 30}
    stop_timeout: 3
  - id: planner
    module: cgda_planner
    needs: [sim, worker, control, tracker]
    spawn: early                # imports while its needs start (modules/supervisor/gate.py)
    parameters:
      scene: apps/scenes/paint_wall.yaml
      library: runs/library
      runs: runs
      demos: paint
      order: [0, 1, 2, 3, 7, 6, 5, 4, 8, 9, 10, 11, 15, 14, 13, 12]
      execute: PAINT
      set: [strategy=iet, optimizer=cmaes, arm=rightArm, "joints=[0,1,3]", seed=0, epsilon=8, segment=0.5, warm_start=true,
            "options={\"restarts\": 6, \"max_evaluations\": 5000}"]
      exit: true
    ready: {timeout: 30}
    restart: on-abnormal        # killed (SIGKILL, OOM): started again, it resumes from its checkpoint; a job's
    max_restarts: 3             # own exit code (0 met, 3 not met, 1 failed) is the app's result, not restarted
    restart_window: 600
    stop_timeout: 10
