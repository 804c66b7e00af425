from modules.dart_sim.module import DartSim

raise SystemExit(DartSim.main())
