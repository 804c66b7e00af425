"""The bus's own messages: RPC requests and replies, events. Each interface's schemas are in its
contract (`shared.contracts`)."""
from __future__ import annotations

from typing import Any

import msgspec

from shared.bus.codec import message


@message("cgda.RpcRequest", 1)
class RpcRequest(msgspec.Struct):
    """A word command as YARP's `yarp rpc` sends it: ["set", "pos", 0, 10.0]."""
    words: list[Any]


@message("cgda.RpcReply", 1)
class RpcReply(msgspec.Struct, kw_only=True):
    """A command's result: `value` when `ok`, else the reason in `error` (YARP's [ok] / [fail])."""
    ok: bool
    value: Any = None
    error: str = ""


@message("cgda.Event", 1)
class Event(msgspec.Struct, kw_only=True):
    """Something worth a log line on the bus: a module started, a restart, a fault."""
    kind: str
    source: str
    text: str = ""
    data: dict[str, Any] = msgspec.field(default_factory=dict)
    stamp: float = 0.0
