from modules.controller_manager.module import ControllerManager

raise SystemExit(ControllerManager.main())
