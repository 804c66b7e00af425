"""A host's agent (`cgda agent --host NAME`, the role of `yarprun --server`): it starts, watches and
stops processes on its host for a supervisor elsewhere, and streams their output back.

Each agent holds a router linked to the supervisor's; the processes it starts connect to the
agent's router, so a module on another host reaches the rest of the system through the link.
Words on `agent/<host>/rpc`: `spawn TOKEN ID ARGV ENV` (ARGV a list whose leading `python` is the
agent's interpreter, ENV a map laid over the agent's environment, which sets the bus endpoints
itself) → `{pid, host}`; `stop TOKEN TIMEOUT` (SIGINT, SIGTERM, SIGKILL, TIMEOUT s each; true when it was
running, and the exit comes as an event); `ps`; `logs ID [LINES]` (the tail of the log the agent keeps). Output lines
and exits of every process arrive, in order, as `cgda.ProcessOutput` on `agent/<host>/events`,
tagged with the TOKEN the caller chose, so a caller knows its own process before the pid is back.
"""
from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, Callable

import msgspec

from shared.bus.codec import message
from shared.bus.rpc import NoAnswer
from shared.contracts.keys import agent_events, agent_rpc

if TYPE_CHECKING:
    from shared.bus.node import Node, Subscriber

DEFAULT_LISTEN = "tcp/127.0.0.1:7448"
"""The agent's router endpoint: loopback, since whoever reaches it may have processes started."""


def agent_name(host: str) -> str:
    """The agent's module name, hence its presence token `@alive/agent-<host>`."""
    return f"agent-{host}"


@message("cgda.ProcessOutput", 1)
class ProcessOutput(msgspec.Struct, kw_only=True):
    """Lines a process printed, or its exit (`exited`, with `returncode`: -N for signal N)."""
    token: str
    id: str
    lines: list[str] = msgspec.field(default_factory=list)
    exited: bool = False
    returncode: int | None = None


class AgentClient:
    """One host's agent from another process: start, stop, list, read logs, follow the output."""

    def __init__(self, node: Node, host: str, timeout: float = 5.0) -> None:
        self.node, self.host = node, host
        self.rpc = node.client(agent_rpc(host), timeout=timeout)

    def wait(self, timeout: float) -> bool:
        """True once the agent answers `status`, False after `timeout` s. Its presence token was
        seen to arrive before queries reached its words (no reply at once), so presence is not enough."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                self.rpc.call("status")
                return True
            except NoAnswer:
                if time.monotonic() >= deadline:
                    return False
                time.sleep(0.02)

    def spawn(self, token: str, module_id: str, argv: list[str], env: dict[str, str]) -> int:
        """Starts `argv` on the agent's host; its pid. RpcError: the agent refused or does not answer."""
        return int(self.rpc.call("spawn", token, module_id, argv, env)["pid"])

    def stop(self, token: str, timeout: float) -> bool:
        """Starts stopping the process; False when it is not running (its exit event is sent or on its way)."""
        return bool(self.rpc.call("stop", token, timeout))

    def ps(self) -> list[dict[str, Any]]:
        return list(self.rpc.call("ps"))

    def logs(self, module_id: str, lines: int = 100) -> list[str]:
        return list(self.rpc.call("logs", module_id, lines))

    def events(self, on_output: Callable[[ProcessOutput], None]) -> Subscriber[ProcessOutput]:
        return self.node.subscriber(agent_events(self.host), ProcessOutput, on_message=on_output, latched=False)
