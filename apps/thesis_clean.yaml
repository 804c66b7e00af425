# Thesis 7.3.1: CLEAN by full and by individual evolution with the thesis's GA and DTW fitness, then the
# same with CMA-ES; ε = 20 mm.
#   cgda run apps/thesis_clean.yaml
# Scripted demonstrations (the marker in TEO's left hand once round a 30 cm circle in the frontal plane,
# six repetitions and a wrong one) are learned (DMF → generalization, features X Y Z); the four jobs
# run in sequence, each evolving joints 0, 1, 3 in kinematic rollouts (two simulator processes), then
# streaming the winner through the controller manager to the dynamic simulation while the camera
# tracker measures the marker. The thesis: full evolution leaves an error in Z, individual evolution
# keeps every point within 20 mm. Each job writes its own report folder (summary.json: strategy,
# optimizer, metric, evaluations, per-point errors, criterion, success) and one line of result in the
# log. Exit code 0 when every job met its criterion (every point within 20 mm), 3 when one did not, so
# a run that reproduces the thesis's full evolution exits 3.
# Sizing (override these alone for a reduced run): points, repetitions, max-evaluations, no-perform.
name: thesis_clean
description: thesis 7.3.1, CLEAN by full and individual evolution (GA, then CMA-ES; DTW fitness)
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
  - id: worker
    module: rollout_worker
    parameters: {scene: clean}
    ready: {queryables: [teoSim/rollout/worker], timeout: 30}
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
    needs: [sim, worker, control, tracker]
    spawn: early                # imports while its needs start (modules/supervisor/gate.py)
    parameters:
      scene: clean
      library: runs/library
      runs: runs
      demos: clean
      centre: [633, 533, 456]
      repetitions: 6
      points: 10
      max-evaluations: 20000
      execute: CLEAN
      set: [arm=leftArm, "joints=[0,1,3]", seed=0, metric=dtw, epsilon=20, segment=0.5]
      jobs: ["strategy=full optimizer=ga", "strategy=individual optimizer=ga",
             "strategy=individual optimizer=ga-lab options='{\"gene_bounds\":null}'",
             "strategy=full optimizer=cmaes", "strategy=individual optimizer=cmaes"]
      exit: true
    ready: {timeout: 30}
    restart: on-abnormal        # killed (SIGKILL, OOM): started again, it resumes from its checkpoint; a job's
    max_restarts: 3             # own exit code (0 met, 3 not met, 1 failed) is the app's result, not restarted
    restart_window: 600
    stop_timeout: 10
