from modules.cgda_planner.module import Planner

raise SystemExit(Planner.main())
