from modules.recorder.recorder import Recorder

raise SystemExit(Recorder.main())
