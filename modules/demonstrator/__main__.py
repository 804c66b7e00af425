from modules.demonstrator.module import Demonstrator

raise SystemExit(Demonstrator.main())
