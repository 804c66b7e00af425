from modules.recorder.playback import Player

raise SystemExit(Player.main())
