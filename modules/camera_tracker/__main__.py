from modules.camera_tracker.module import CameraTracker

raise SystemExit(CameraTracker.main())
