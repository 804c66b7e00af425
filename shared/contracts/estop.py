"""The system-wide software emergency stop: its schema and a thin client.

`<prefix>/estop` carries announcements (`EStop`: engaged or reset, with reason, source and stamp);
every control board of every part subscribes and obeys at once. Zenoh keeps no sample once the
announcing tool has exited, so the latch lives in the boards: each answers queries on
`<prefix>/estop/<part>` with the estop state it obeys, and a board that starts asks the others
(`<prefix>/estop/*`) and adopts the newest state, so a board (re)started while the estop is engaged
comes up engaged. The newest announcement (by `stamp`) wins everywhere; the latch is lost only if
every board is down at once.
"""
from __future__ import annotations

import os
import socket
import time
from typing import TYPE_CHECKING, Annotated

import msgspec

from shared.bus.codec import DecodeError, decode, encode, encoding_of, message, unit
from shared.contracts import keys

if TYPE_CHECKING:
    from shared.bus.node import Node


@message("cgda.EStop", 1)
class EStop(msgspec.Struct, kw_only=True):
    """The emergency stop's state: engaged until an explicit reset, and who said so."""
    engaged: bool
    reason: str = ""
    source: str = ""                          # who engaged or reset it: tool, host and pid
    stamp: Annotated[float, unit("s", "wall clock of the announcement; the newest one wins")] = 0.0


@message("cgda.EStopQuery", 1)
class EStopQuery(msgspec.Struct, kw_only=True):
    """Asks boards for the estop state they obey (answered with an EStop)."""


RELEASED = EStop(engaged=False)
"""What a board obeys when nobody ever engaged the estop."""


def states(node: Node, prefix: str, timeout: float = 1.0) -> dict[str, EStop]:
    """The estop state every live board obeys, by part (`<prefix>/estop/<part>` keys answering);
    replies that do not decode are left out."""
    out: dict[str, EStop] = {}
    for reply in node.session.get(keys.estop_state(prefix, "*"), payload=encode(EStopQuery()),
                                  encoding=encoding_of(EStopQuery), timeout=timeout):
        if (ok := reply.ok) is None:
            continue
        try:
            out[str(ok.key_expr).rsplit("/", 1)[-1]] = decode(ok.payload.to_bytes(), EStop, str(ok.encoding))
        except DecodeError:
            continue
    return out


def newest(found: dict[str, EStop]) -> EStop:
    """The state to obey among several boards' answers: the newest announcement."""
    return max(found.values(), key=lambda s: s.stamp, default=RELEASED)


class EStopClient:
    """Engages and resets the estop of every board under one prefix (`cgda estop`, the console)."""

    def __init__(self, node: Node, prefix: str, tool: str = "cgda estop") -> None:
        self.node, self.prefix = node, prefix
        self.source = f"{tool} on {socket.gethostname()} (pid {os.getpid()})"
        self._pub = node.publisher(keys.estop(prefix), EStop, latched=False)

    def announce(self, engaged: bool, reason: str = "", wait: float = 2.0) -> dict[str, EStop]:
        """Sends the announcement to every board listening and returns what each board obeys
        afterwards (empty: no board listens, so nothing is latched)."""
        if not self._pub.wait_matching(wait):
            return {}
        stamp = time.time()
        self._pub.put(EStop(engaged=engaged, reason=reason, source=self.source, stamp=stamp))
        deadline = time.monotonic() + wait
        while True:                  # until every board that answers has taken it (or the wait is over)
            found = states(self.node, self.prefix, timeout=wait)
            if all(s.stamp >= stamp for s in found.values()) or time.monotonic() > deadline:
                return found
            time.sleep(0.02)

    def engage(self, reason: str = "", wait: float = 2.0) -> dict[str, EStop]:
        return self.announce(True, reason or "engaged by an operator", wait)

    def reset(self, wait: float = 2.0) -> dict[str, EStop]:
        return self.announce(False, "reset", wait)
