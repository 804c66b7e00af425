from modules.rollout_worker.module import RolloutWorker

raise SystemExit(RolloutWorker.main())
