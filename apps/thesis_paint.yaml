# Thesis 7.3.2: PAINT by incrementally evolved trajectories (Algorithm 1) with the thesis's GA, twice:
# with the thesis's feature, % of the wall painted, judged by the thesis's criterion (the number of
# squares painted: % alone cannot say which), and with ours, % and the painted region's centroid,
# judged by the squares painted in the demonstrated order.
#   cgda run apps/thesis_paint.yaml
# Scripted demonstrations (16 squares, one per second, boustrophedon order, five repetitions and a
# wrong one) are learned twice: PAINT_THESIS recording % painted only, PAINT recording % and centroid.
# Each job evolves TEO's right arm (joints 0, 1, 3) in kinematic rollouts over two simulator processes
# and streams the winner through the controller manager to the dynamic simulation while the camera
# tracker measures the wall. Each report folder's summary.json has the criterion and success, and
# `time_per_point`: the seconds and evaluations per point with their least-squares lines, Pearson r and
# verdict (Fig. 7.14: "time per IET point grows about linearly"), beside the lab's own evaluations per
# point for this experiment (xgnitive's steady-state GA); time_per_point.png draws them.
# Exit code 0 when both jobs met their criterion.
# Sizing (override these alone for a reduced run): order (the squares), repetitions, max-evaluations,
# no-perform.
name: thesis_paint
description: thesis 7.3.2, PAINT by IET with the thesis's feature and criterion, and with ours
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
      repetitions: 5
      max-evaluations: 5000
      execute: PAINT
      set: [strategy=iet, optimizer=ga, arm=rightArm, "joints=[0,1,3]", seed=0, segment=0.5]
      jobs: ["action=PAINT_THESIS features=painted epsilon=3",
             "action=PAINT features=painted,painted_Y,painted_Z epsilon=8"]
      exit: true
    ready: {timeout: 30}
    restart: on-abnormal        # killed (SIGKILL, OOM): started again, it resumes from its checkpoint; a job's
    max_restarts: 3             # own exit code (0 met, 3 not met, 1 failed) is the app's result, not restarted
    restart_window: 600
    stop_timeout: 10
