"""A real module for bus tests: relays every shared message type from `<prefix>/relay/in/<Type>`
to `<prefix>/relay/out/<Type>`, reports how many bad samples it rejected, and answers typed
requests on `<prefix>/<name>/echo` (an Event back after `stamp` seconds; kind "fail" is refused)."""
from __future__ import annotations

import time

from shared.bus import RpcError, messages as m
from shared.contracts.board import JointCommand, JointState
from shared.contracts.camera import Image
from shared.contracts.tracker import Features
from shared.module import Module

TYPES = (JointState, JointCommand, Features, Image, m.Event)


class Relay(Module):
    name = "relay"
    period = 0.05

    def configure(self, args) -> None:
        self.subs = []
        for cls in TYPES:
            pub = self.node.publisher(self.key("relay", "out", cls.__name__), cls)
            self.subs.append(self.node.subscriber(self.key("relay", "in", cls.__name__), cls, depth=64,
                                                  on_message=pub.put, latched=False))
        self.vocabulary.add("get errors", lambda: {s.cls.__name__: s.errors for s in self.subs},
                            help="rejected samples per input", read=True)
        self.vocabulary.add("get received", lambda: {s.cls.__name__: s.received for s in self.subs})
        self.node.serve_typed(self.key(args.name, "echo"), m.Event, self.echo)

    @staticmethod
    def echo(event: m.Event) -> m.Event:
        if event.kind == "fail":
            raise RpcError(f"refused: {event.text}")
        time.sleep(event.stamp)
        return event


if __name__ == "__main__":
    raise SystemExit(Relay.main())
