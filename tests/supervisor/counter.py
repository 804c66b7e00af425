"""A tiny real module for supervisor tests: publishes a counter on `<prefix>/<name>/count`.

Flags make it misbehave on purpose: slow to configure, or exit with a code after some updates.
"""
from __future__ import annotations

import argparse
import time

from shared.bus.messages import Event
from shared.module import Module


class Counter(Module):
    name = "counter"
    period = 0.05

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--configure-delay", type=float, default=0.0, help="seconds spent in configure")
        parser.add_argument("--exit-after", type=int, default=None, help="updates before exiting")
        parser.add_argument("--exit-code", type=int, default=0, help="exit code when --exit-after is reached")
        parser.add_argument("--listen-to", default=None, help="a counter key to subscribe to")

    def configure(self, args: argparse.Namespace) -> None:
        time.sleep(args.configure_delay)      # the slow start being tested
        self.pub = self.node.publisher(self.key(args.name, "count"), Event)
        self.sub = self.node.subscriber(args.listen_to, Event) if args.listen_to else None

    def status(self) -> dict[str, int]:
        return {"received": self.sub.received if self.sub else 0}

    def update(self) -> None:
        if self.sub is not None:
            self.sub.latest()                 # reads what arrived, so `received` counts it
        self.pub.put(Event(kind="count", source=self.args.name, data={"n": self.updates}, stamp=time.time()))
        if self.args.exit_after is not None and self.updates + 1 >= self.args.exit_after:
            raise SystemExit(self.args.exit_code)


if __name__ == "__main__":
    raise SystemExit(Counter.main())
