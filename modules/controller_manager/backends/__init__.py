"""Hardware back ends behind one interface (see `base`)."""
from modules.controller_manager.backends.base import (
    Backend, BackendError, FaultError, JointReading, LimitError, Mode, make_backend, register_backend,
)

__all__ = ["Backend", "BackendError", "FaultError", "JointReading", "LimitError", "Mode",
           "make_backend", "register_backend"]
