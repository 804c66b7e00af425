"""`python -m modules.can_drives`: emulated iPOS drives and CUI encoders on a CAN bus that crosses processes."""
from modules.can_drives.module import CanDrives

raise SystemExit(CanDrives.main())
