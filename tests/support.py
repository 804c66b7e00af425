"""What every test area shares: a fresh loopback port and namespace, and module processes that
are always ended by their pid. Import as `from tests.support import Bus, wait_until`."""
from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import Iterator

from shared.bus import BusSettings, Node, free_endpoint

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
_names = itertools.count()



class Bus:
    """One isolated Zenoh network for one test: a router endpoint and a namespace."""

    def __init__(self) -> None:
        self.endpoint = free_endpoint()
        self.namespace = f"test-{uuid.uuid4().hex[:8]}"
        self.router = Node(f"router{next(_names)}", self.settings(mode="router", listen=(self.endpoint,),
                                                                    connect=()), presence=False)
        self._nodes: list[Node] = [self.router]
        self._procs: list[subprocess.Popen[bytes]] = []
        self._outputs: dict[int, tuple[list[bytes], threading.Thread]] = {}

    def settings(self, **kw: object) -> BusSettings:
        base = dict(connect=(self.endpoint,), namespace=self.namespace)
        base.update(kw)
        return BusSettings(**base)  # type: ignore[arg-type]

    def env(self) -> dict[str, str]:
        return {**os.environ, **self.settings().to_env(), "PYTHONPATH": str(ROOT)}

    def node(self, name: str | None = None) -> Node:
        n = Node(name or f"client{next(_names)}", self.settings())
        self._nodes.append(n)
        return n

    def spawn(self, *argv: str, name: str | None = None, ready_timeout: float = 15.0) -> subprocess.Popen[bytes]:
        """Starts `python -m …`/script argv joined to this bus; waits for its presence token if named."""
        proc = subprocess.Popen([sys.executable, *argv], env=self.env(), cwd=ROOT,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self._procs.append(proc)
        lines: list[bytes] = []       # drained all along: a full pipe would block the module's logging
        reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, b"")), daemon=True)
        reader.start()
        self._outputs[proc.pid] = (lines, reader)
        if name:
            presence = self.router.watch_presence()
            if not presence.wait(lambda alive: name in alive, ready_timeout):
                proc.kill()
                raise AssertionError(f"{name} did not come up within {ready_timeout} s:\n{self.output(proc, 5)}")
        return proc

    def output(self, proc: subprocess.Popen[bytes], wait: float | None = None) -> str:
        """What `proc` printed so far, or in all once it has exited within `wait` seconds."""
        lines, reader = self._outputs[proc.pid]
        if wait is not None:
            proc.wait(timeout=wait)
            reader.join(timeout=wait)
        return b"".join(lines).decode(errors="replace")

    def close(self) -> None:
        for proc in self._procs:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=3)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
            self._outputs[proc.pid][1].join(timeout=3)
        for node in reversed(self._nodes):
            node.close()


def wait_until(predicate, timeout: float, step: float = 0.01) -> bool:
    """Polls a condition that has no event to wait on (e.g. a counter in another process)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return bool(predicate())


def interrupt(proc: subprocess.Popen, timeout: float) -> None:
    """Ends a process we started as Ctrl-C would (it cleans up), by SIGKILL if it outlives `timeout`."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
