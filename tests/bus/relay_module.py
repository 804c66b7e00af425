"""A real module for bus tests: relays every shared message type from `<prefix>/relay/in/<Type>`
to `<prefix>/relay/out/<Type>`, reports how many bad samples it rejected, and answers typed
requests on `<prefix>/<name>/echo` (an Event back after `stamp` seconds; kind "fail" is refused;
a request that waited over 2 s in the queue is not run). `nap S` is an ordinary command that sleeps;
`wait S` a long one (declared 30 s) that returns early on `stop`."""
from __future__ import annotations

import threading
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
        self.naps = 0
        self.stopped = threading.Event()
        self.vocabulary.add("nap", self.nap, help="sleep S seconds, as an ordinary command", args="S")
        self.vocabulary.add("wait", self.wait, help="wait S seconds or until stop", args="S", timeout=30.0)
        self.vocabulary.add("stop", self.stopped.set, help="ends a wait")
        self.vocabulary.add("get naps", lambda: self.naps, help="naps taken", read=True)
        self.node.serve_typed(self.key(args.name, "echo"), m.Event, self.echo, timeout=2.0)

    def nap(self, seconds: float) -> int:
        time.sleep(float(seconds))
        self.naps += 1
        return self.naps

    def wait(self, seconds: float) -> str:
        self.stopped.clear()
        return "stopped" if self.stopped.wait(float(seconds)) else "timeout"

    @staticmethod
    def echo(event: m.Event) -> m.Event:
        if event.kind == "fail":
            raise RpcError(f"refused: {event.text}")
        time.sleep(event.stamp)
        return event


if __name__ == "__main__":
    raise SystemExit(Relay.main())
