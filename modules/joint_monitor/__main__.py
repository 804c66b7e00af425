from modules.joint_monitor.module import JointMonitor

raise SystemExit(JointMonitor.main())
