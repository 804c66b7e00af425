"""Modules on other hosts, started by that host's agent (`cgda agent`, shared/contracts/agent.py).

A RemoteProcess offers what a local ManagedProcess does (pid, running, returncode, uptime, stop,
on_exit), so restart policy, stop order and status treat both alike. Its output arrives on the
agent's event stream and goes, like a local module's, to the console and to the run folder's
`logs/<id>.log`. When the agent disappears (its presence token goes: killed, host down, link
lost) every process it ran for us counts as exited with no code (status 1): restarted by policy
if the agent is back in time, else failed, never silently lost.
"""
from __future__ import annotations

import threading
import time
import uuid
from pathlib import Path
from typing import Callable

import zenoh

from modules.supervisor.process import Console
from shared.bus import NoAnswer, Node, RpcError
from shared.bus.keys import alive_key
from shared.contracts.agent import AgentClient, ProcessOutput, agent_name
from shared.contracts.keys import agent_rpc


class AgentLink:
    """One host's agent as the supervisor sees it: its presence, its words and its output stream,
    each line handed to the RemoteProcess it belongs to."""

    def __init__(self, node: Node, host: str, timeout: float) -> None:
        self.host, self.timeout = host, timeout
        self.client = AgentClient(node, host, timeout=timeout)
        ns = node.settings.namespace
        self.hint = (f"start it there with `cgda agent --host {host} --connect {','.join(node.settings.listen)}"
                     f"{f' --namespace {ns}' if ns else ''}`")
        self._procs: dict[str, RemoteProcess] = {}
        self._lock = threading.Lock()
        self._answers = False
        self._unreached: set[str] = set()   # tokens of processes we gave up on while cut off from their agent
        self._events = self.client.events(self._on_output)
        self._token_sub = node.session.liveliness().declare_subscriber(
            alive_key(agent_name(host)), self._on_presence, history=True)

    def close(self) -> None:
        """Undeclares the presence subscriber (a callback subscriber left declared can hang the session's close)."""
        self._token_sub.undeclare()

    def wait(self) -> None:
        """Returns once the agent answers; raises NoAnswer saying how to start it otherwise.

        An agent back after a lost link may still run what we counted as exited: that is stopped
        first, so a restart never leaves two copies of a module on its host."""
        if not self._answers:
            if not self.client.wait(self.timeout):
                raise NoAnswer(f"no agent for host {self.host} answers on {agent_rpc(self.host)} within "
                               f"{self.timeout:g} s; {self.hint}")
            self._answers = True
            for token in sorted(self._unreached):
                self.client.stop(token, 1.0)
            self._unreached.clear()

    def spawn(self, label: str, argv: list[str], env: dict[str, str], log_file: Path, console: Console,
              on_exit: Callable[["RemoteProcess"], None]) -> "RemoteProcess":
        self.wait()
        return RemoteProcess(self, label, argv, env, log_file, console, on_exit)

    def _on_presence(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            return
        self._answers = False
        with self._lock:
            procs = list(self._procs.values())
            self._unreached.update(self._procs)
        for proc in procs:
            proc.lost(f"the agent of host {self.host} is gone")

    def _on_output(self, out: ProcessOutput) -> None:
        with self._lock:
            proc = self._procs.get(out.token)
        if proc is not None:
            proc.output(out)

    def _register(self, proc: "RemoteProcess") -> None:
        with self._lock:
            self._procs[proc.token] = proc

    def _forget(self, proc: "RemoteProcess") -> None:
        with self._lock:
            self._procs.pop(proc.token, None)


class RemoteProcess:
    """A module its host's agent started for us. `on_exit(self)` is called (from a Zenoh callback
    thread) when the agent reports its exit or the agent goes."""

    def __init__(self, link: AgentLink, label: str, argv: list[str], env: dict[str, str], log_file: Path,
                 console: Console, on_exit: Callable[["RemoteProcess"], None]) -> None:
        self.label, self.argv, self.host = label, argv, link.host
        self.token = uuid.uuid4().hex
        self.started = time.monotonic()
        self.exited = threading.Event()
        self.returncode: int | None = None
        self._link, self._console, self._on_exit = link, console, on_exit
        self._spawned = threading.Event()        # output may arrive before the pid does: it waits
        log_file.parent.mkdir(parents=True, exist_ok=True)
        self._log = log_file.open("a", encoding="utf-8")
        self._log_lock = threading.Lock()
        link._register(self)
        try:
            self.pid = link.client.spawn(self.token, label, argv, env)
        except RpcError as exc:
            link._forget(self)
            self._log.close()
            self._spawned.set()
            raise OSError(f"{label}: cannot start on host {self.host}: {exc}") from None
        self._write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} started pid {self.pid} on {self.host}: {' '.join(argv)}")
        self._spawned.set()

    def _write(self, text: str) -> None:
        with self._log_lock:
            if not self._log.closed:
                self._log.write(text + "\n")
                self._log.flush()

    def output(self, out: ProcessOutput) -> None:
        self._spawned.wait(self._link.timeout)
        for line in out.lines:
            self._write(line)
            self._console.line(self.label, line)
        if out.exited:
            self._finish(out.returncode, f"exited with code {out.returncode}")

    def lost(self, why: str) -> None:
        self._console.line(self.label, f"# {why}: counted as exited")
        self._finish(None, f"lost: {why}")

    def _finish(self, returncode: int | None, what: str) -> None:
        with self._log_lock:
            if self.exited.is_set():
                return
            self.returncode = returncode
            self._log.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} {what}\n")
            self._log.close()
            self.exited.set()
        self._link._forget(self)
        self._on_exit(self)

    @property
    def running(self) -> bool:
        return not self.exited.is_set()

    def uptime(self) -> float:
        return time.monotonic() - self.started

    def stop(self, timeout: float) -> int | None:
        """Asks the agent for SIGINT, SIGTERM, SIGKILL (`timeout` s each) and waits for the exit it reports."""
        if not self.running:
            return self.returncode
        try:
            stopping = self._link.client.stop(self.token, timeout)
        except RpcError as exc:
            self.lost(f"the agent of host {self.host} did not take the stop ({exc})")
            return None
        wait = (3 * timeout if stopping else 0.0) + self._link.timeout   # not running: its exit is on its way
        if not self.exited.wait(wait):
            self.lost(f"the agent of host {self.host} reported no exit within {wait:g} s")
        return self.returncode
