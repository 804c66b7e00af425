"""The life every module shares, after YARP's RFModule: configure → periodic update → respond to
RPC → interrupt → close.

A module subclass holds only its own logic; the session, presence, the `<name>/rpc` vocabulary
with `help` / `status` / `quit`, signals and logging live here. SIGINT or SIGTERM, or `quit`
over RPC, end `main()` within one period plus close time (well under a second for a sane update;
a bus that does not close within `CLOSE_TIMEOUT` is logged and the process exits without it).

Which thread runs what:
- `add_arguments`, `configure`, `update` (every `period` s), `interrupt` and `close` run on the
  main thread, in that order; `<name>/rpc` and `@alive/<name>` appear only after `configure`, so
  "alive" means configured and serving;
- a subscriber's `on_message` callback runs on zenoh-python's thread for that subscriber, once per
  sample: keep it short and never block it (a `Subscriber` without a callback queues samples for
  `update` to read instead);
- RPC handlers run on one worker thread per served key, so a slow command on one key never holds
  up another key; a command declared longer than an ordinary one (`timeout=` above the default,
  e.g. `wait`) runs on a thread of its own, so `stop` is answered while it runs. State handlers
  share with `update` or with each other is replaced whole or guarded by a lock. Requests above
  their command's size limit, malformed, or past their deadline are refused before a handler
  runs, and counted in `status` (`rpc_refused`).

Exit code: 0 after a clean stop, 1 when `configure` raised, 2 when the router cannot be reached;
a module that ends on its own with a result sets `self.exit_code` and calls `self.stop()` (the
planner's `--exit` returns its job's code this way).
"""
from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, ClassVar, Sequence

from shared.bus import BusSettings, Node, Vocabulary, join, validate_chunk
from shared.contracts import keys


CLOSE_TIMEOUT = 2.0
"""Seconds the bus may take to close at exit (about 10 ms when well, up to 1 s for replies still on
their way out): Zenoh's session close was seen to hang, rarely, until whoever waited killed it."""


class Module:
    """Subclass, set `name` and `period`, override the hooks, and call `main()`."""

    name: ClassVar[str] = "module"
    period: ClassVar[float] = 0.1
    description: ClassVar[str] = ""

    def __init__(self) -> None:
        self.node: Node
        self.args: argparse.Namespace
        self.prefix: str = "teoSim"
        self.log = logging.getLogger(self.name)
        self.vocabulary = Vocabulary(status=self._status)
        self.updates = 0
        self.exit_code = 0
        self._stop = threading.Event()

    # -- hooks a module overrides --------------------------------------------------------------
    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        """Module-specific flags."""

    def configure(self, args: argparse.Namespace) -> None:
        """Declares keys and vocabulary, loads config; raising here fails the start cleanly."""

    def update(self) -> None:
        """Called every `period` seconds on the main thread."""

    def status(self) -> dict[str, Any]:
        """Extra fields for the `status` reply."""
        return {}

    def interrupt(self) -> None:
        """Unblocks whatever the module waits on; called once when stopping."""

    def close(self) -> None:
        """Releases the module's own resources; the bus is closed after this."""

    # -- shared machinery ----------------------------------------------------------------------
    def key(self, *chunks: str) -> str:
        """A key under this module's prefix: key('hw', 'leftArm', 'state') → 'teoSim/hw/leftArm/state'."""
        return join(self.prefix, *chunks)

    def stop(self) -> None:
        self._stop.set()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    @classmethod
    def parser(cls) -> argparse.ArgumentParser:
        p = argparse.ArgumentParser(prog=f"python -m {cls.__module__.rsplit('.', 1)[0]}",
                                    description=cls.description or cls.__doc__)
        g = p.add_argument_group("standard module flags")
        g.add_argument("--name", default=cls.name, help="module name: presence @alive/NAME and RPC NAME/rpc")
        g.add_argument("--prefix", default=None, help="key prefix, the YARP_PORT_PREFIX role (env CGDA_PREFIX)")
        g.add_argument("--connect", default=None, help="Zenoh endpoints to connect to, comma-separated (env CGDA_CONNECT)")
        g.add_argument("--listen", default=None, help="Zenoh endpoints to listen on (env CGDA_LISTEN)")
        g.add_argument("--namespace", default=None, help="Zenoh namespace isolating one experiment (env CGDA_NAMESPACE)")
        g.add_argument("--config", type=Path, default=None, help="Zenoh config file (TLS, user/password, ACL)")
        g.add_argument("--log-level", default=os.environ.get("CGDA_LOG_LEVEL", "INFO"),
                       choices=["DEBUG", "INFO", "WARNING", "ERROR"])
        g.add_argument("--period", type=float, default=cls.period, help="seconds between updates")
        cls.add_arguments(p)
        return p

    @staticmethod
    def settings_from(args: argparse.Namespace) -> BusSettings:
        return BusSettings.from_flags(args.connect, args.listen, args.namespace, args.config, args.prefix)

    @classmethod
    def main(cls, argv: Sequence[str] | None = None) -> int:
        """Runs the module until a signal or `quit`; the exit code says whether it started."""
        args = cls.parser().parse_args(argv)
        logging.basicConfig(level=args.log_level, stream=sys.stderr,
                            format="%(asctime)s %(levelname)s %(name)s: %(message)s")
        return cls().run(args)

    def run(self, args: argparse.Namespace) -> int:
        self.args = args
        self.log = logging.getLogger(validate_chunk(args.name, "module name"))
        self.period = args.period
        settings = self.settings_from(args)
        self.prefix = settings.prefix
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: self._stop.set())
        self.vocabulary.add("quit", self._quit, help="stop the module")
        try:
            self.node = Node(args.name, settings, presence=False)
        except ConnectionError as exc:
            self.log.error("%s", exc)
            return 2
        try:
            self.configure(args)
        except Exception as exc:
            self.log.error("configure failed: %s", exc, exc_info=self.log.isEnabledFor(logging.DEBUG))
            self.node.close()
            return 1
        self.node.serve(keys.module_rpc(args.name), self.vocabulary)
        self.node.announce()              # presence last: "alive" means configured and serving
        self.log.info("running (prefix %s, period %g s)", self.prefix, self.period)
        try:
            self._loop()
        finally:
            self.interrupt()
            self.close()
            watchdog = threading.Timer(CLOSE_TIMEOUT, self._exit_unclosed)
            watchdog.daemon = True
            watchdog.start()
            self.node.close()
            watchdog.cancel()
            self.log.info("closed")
        return self.exit_code

    def _exit_unclosed(self) -> None:
        """Ends a process whose bus did not close in time: its own resources are released by now,
        and a module that never exits is worse for a supervisor than one that exits unclosed."""
        self.log.error("the bus did not close within %g s: exiting without it", CLOSE_TIMEOUT)
        for handler in logging.getLogger().handlers:
            handler.flush()
        sys.stdout.flush()
        os._exit(self.exit_code)

    def _loop(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            try:
                self.update()
            except Exception:
                self.log.exception("update failed")
                raise
            self.updates += 1
            next_t += self.period
            delay = next_t - time.monotonic()
            if delay < 0:                  # overran: do not try to catch up in a burst
                next_t, delay = time.monotonic(), 0
            self._stop.wait(delay)

    def _status(self) -> dict[str, Any]:
        return {"name": self.args.name, "prefix": self.prefix, "period": self.period,
                "updates": self.updates, "pid": os.getpid(), "rpc_refused": dict(self.node.refused),
                **self.status()}

    def _quit(self) -> str:
        self._stop.set()
        return "bye"
