"""Hardware back ends behind one interface (`base`), offered by name with their parameters
(`registry`); a back end's own module is imported only when it is used."""
from modules.controller_manager.backends.base import (
    Backend, BackendError, FaultError, JointReading, LimitError, PartContext,
)
from modules.controller_manager.backends.registry import (
    BACKENDS, BackendEntry, Parameter, add_backend_arguments, backend_from, make_backend, register_backend,
)

__all__ = ["BACKENDS", "Backend", "BackendEntry", "BackendError", "FaultError", "JointReading", "LimitError",
           "Parameter", "PartContext", "add_backend_arguments", "backend_from", "make_backend",
           "register_backend"]
