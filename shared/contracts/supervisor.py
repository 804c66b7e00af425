"""The supervisor (`cgda run`): its module states as one vocabulary, the `status` it answers on
`supervisor/rpc`, and a thin typed client, so `status`, `cgda ls` and tests name states alike.

A module's life: pending → starting → running; on an exit that the restart policy restarts,
backoff → starting again; when the policy gives up (budget spent) or it ended with a failure,
failed; ended with code 0, exited; stopped by the supervisor, stopping → stopped.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal, get_args

import msgspec

from shared.bus.codec import message, unit
from shared.contracts.keys import module_rpc

if TYPE_CHECKING:
    from shared.bus.node import Node

SUPERVISOR_NAME = "supervisor"
"""The supervisor's module name: presence `@alive/supervisor`, RPC `supervisor/rpc`."""

State = Literal["pending", "starting", "running", "backoff", "stopping", "stopped", "exited", "failed"]
STATES: dict[State, str] = {
    "pending": "not started yet: waiting for the modules it needs",
    "starting": "spawned, not yet ready (presence, samples, answers)",
    "running": "ready and serving",
    "backoff": "exited; the restart policy starts it again after its backoff delay",
    "stopping": "being stopped by the supervisor (SIGINT, SIGTERM, SIGKILL)",
    "stopped": "stopped by the supervisor",
    "exited": "ended by itself with exit code 0; not restarted",
    "failed": "ended with a failure and not restarted: the policy never restarts it, or gave up",
}
"""Every state a module of an app can be in, with what it means (the order of a module's life)."""
ACTIVE: frozenset[State] = frozenset({"starting", "running", "backoff", "stopping"})
"""States in which a module still has, or will have again, a process."""
assert set(STATES) == set(get_args(State))

GiveUp = Literal["stop-app", "mark-failed"]
"""What the supervisor does when a module's restart budget is spent (the app file's `on_give_up`)."""


class ModuleStatus(msgspec.Struct, kw_only=True):
    """One module of a running app, as `status` reports it."""
    id: str
    host: str | None
    state: State
    alive: bool                         # its presence token @alive/<id> is live
    restarts: int                       # over the whole run, on request included
    restarts_in_window: int             # policy restarts within its `restart_window`: what the budget counts
    pid: int | None
    last_exit: int | None               # shell style: 128 + N for signal N
    uptime: Annotated[float, unit("s")]
    failed_needs: list[str] = msgspec.field(default_factory=list)   # modules it needs, directly or not, that failed
    gave_up: str | None = None          # why the policy stopped restarting it


@message("cgda.SupervisorStatus", 1)
class AppStatus(msgspec.Struct, kw_only=True):
    """The supervisor's `status`: the app, its bus and every module in start order."""
    app: str
    endpoint: str
    namespace: str | None
    run_dir: str
    main: str | None
    modules: list[ModuleStatus]

    def module(self, module_id: str) -> ModuleStatus:
        return next(m for m in self.modules if m.id == module_id)


class SupervisorClient:
    """The supervisor's RPC from another process (its replies are plain maps; this reads them typed)."""

    def __init__(self, node: Node, timeout: float = 2.0) -> None:
        self.rpc = node.client(module_rpc(SUPERVISOR_NAME), timeout=timeout)

    def status(self) -> AppStatus:
        return msgspec.convert(self.rpc.call("status"), AppStatus)

    def restart(self, module_id: str) -> str:
        return str(self.rpc.call("restart", module_id))

    def stop(self) -> str:
        return str(self.rpc.call("stop"))
