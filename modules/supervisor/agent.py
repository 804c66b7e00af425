"""`cgda agent --host NAME`: this host's arm of the supervisor, as `yarprun --server` is of yarpmanager.

It holds a Zenoh router (`--listen`, loopback by default) linked to the supervisor's (`--connect`),
and starts, watches and stops processes for whoever asks on `agent/<host>/rpc`
(shared/contracts/agent.py): each runs in its own process group, connected to this router, with
its output kept in `<log-dir>/<id>.log` and streamed on `agent/<host>/events` with its exit. The
processes die with the agent (SIGKILL on its death, via util-linux's `setpriv --pdeathsig`; on a
host without it only a clean stop ends them, and the agent warns at start), and a stopped agent
stops them first.

    cgda agent --host pc2 --connect tcp/192.168.1.10:7447 --namespace exp1
    python -m modules.supervisor.agent --host pc2 ...      # the same
"""
from __future__ import annotations

import argparse
import os
import shutil
import socket
import sys
import threading
from collections import deque
from dataclasses import replace
from pathlib import Path
from typing import Any, Optional

import psutil
import typer

from modules.supervisor.process import ManagedProcess, become_subreaper, end_processes
from shared.bus import BusSettings, InvalidKey, RpcError, validate_chunk
from shared.contracts.agent import DEFAULT_LISTEN, ProcessOutput, agent_name
from shared.contracts.keys import agent_events, agent_rpc
from shared.module import Module

_DIE_WITH_AGENT = ["setpriv", "--pdeathsig", "KILL", "--"] if shutil.which("setpriv") else []


def _host_name(text: str) -> str:
    try:
        return validate_chunk(text, "host name")
    except InvalidKey as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _chunk(value: Any, what: str) -> str:
    """A name from a request (a log file's name, a tag), or a [fail] reply naming it."""
    try:
        return validate_chunk(str(value), what)
    except InvalidKey as exc:
        raise RpcError(str(exc)) from None


class _Stream:
    """Where a started process's lines go: the agent's event stream, tagged with the caller's token
    (ManagedProcess calls `line` from its output pump)."""

    def __init__(self, agent: "Agent", token: str, module_id: str) -> None:
        self._agent, self.token, self.id = agent, token, module_id

    def line(self, _label: str, text: str) -> None:
        self._agent.events.put(ProcessOutput(token=self.token, id=self.id, lines=[text]))


class Agent(Module):
    """Starts, watches and stops processes on this host for a supervisor elsewhere."""
    name = "agent"
    period = 1.0

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--host", type=_host_name, default=socket.gethostname(),
                            help="this host's name in app files (`host:`); the agent is named agent-HOST")
        parser.add_argument("--log-dir", type=Path, default=None, help="where process logs are kept "
                                                                       "(default runs/agent-HOST)")

    @classmethod
    def parser(cls) -> argparse.ArgumentParser:
        p = super().parser()
        p.prog = "cgda agent"
        p.set_defaults(name=None)
        return p

    @staticmethod
    def settings_from(args: argparse.Namespace) -> BusSettings:
        """A router on --listen (the processes it starts connect to it), linked to --connect."""
        s = BusSettings.from_flags(args.connect, args.listen or DEFAULT_LISTEN, args.namespace, args.config, args.prefix)
        return replace(s, mode="router")

    def run(self, args: argparse.Namespace) -> int:
        """The agent is named after its host: that is how supervisors find it and notice it go."""
        if args.name not in (None, agent_name(args.host)):
            self.log.error("--name %s: an agent's name is agent-HOST (%s); give --host instead",
                           args.name, agent_name(args.host))
            return 2
        args.name = agent_name(args.host)
        return super().run(args)

    def configure(self, args: argparse.Namespace) -> None:
        listen = self.node.settings.listen
        if any(e.endswith(":0") for e in listen):
            raise ValueError(f"--listen {','.join(listen)}: the processes started here need a known port")
        self.host = args.host
        if not _DIE_WITH_AGENT:
            self.log.warning("no setpriv on this host: what this agent starts outlives it if it is killed")
        self.log_dir: Path = args.log_dir or Path("runs") / agent_name(self.host)
        self.bus_env = {"CGDA_CONNECT": ",".join(listen), "CGDA_LISTEN": "tcp/127.0.0.1:0"}
        self.procs: dict[str, ManagedProcess] = {}
        self.lock = threading.Lock()
        become_subreaper()
        self.events = self.node.publisher(agent_events(self.host), ProcessOutput, latched=False, lossless=True)
        v = self.vocabulary
        v.add("spawn", self.spawn, help="start ARGV (leading `python`: this agent's) with ENV laid over "
                                        "this agent's environment; tags its output with TOKEN", args="TOKEN ID ARGV ENV")
        v.add("stop", self.stop_process, help="SIGINT, SIGTERM, SIGKILL, TIMEOUT s each; false if not running",
              args="TOKEN TIMEOUT")
        v.add("ps", self.ps, help="the processes running here", read=True)
        v.add("logs", self.logs, help="the last LINES of ID's log here", args="ID [LINES]", read=True)
        self.node.serve(agent_rpc(self.host), v)

    def spawn(self, token: str, module_id: str, argv: list[Any], env: dict[str, Any]) -> dict[str, Any]:
        token, module_id = _chunk(token, "token"), _chunk(module_id, "module id")
        if not isinstance(argv, list) or not argv or not isinstance(env, dict):
            raise RpcError("usage: spawn TOKEN ID ARGV ENV, ARGV a non-empty list and ENV a map")
        program, *rest = (str(word) for word in argv)
        program = sys.executable if program == "python" else program
        if shutil.which(program) is None:
            raise RpcError(f"host {self.host}: program {program!r} not found on PATH")
        command = [*_DIE_WITH_AGENT, program, *rest]
        environment = {**os.environ, **{str(k): str(v) for k, v in env.items()}, **self.bus_env}
        try:
            proc = ManagedProcess(module_id, command, environment, self.log_dir / f"{module_id}.log",
                                  _Stream(self, token, module_id), lambda p: self._exited(token, module_id, p))
        except OSError as exc:
            raise RpcError(f"host {self.host}: {exc}") from None
        with self.lock:
            self.procs[token] = proc
            if not proc.running:               # it ended before it was listed: _exited found nothing to drop
                del self.procs[token]
        self.log.info("started %s (pid %d) for token %s", module_id, proc.pid, token)
        return {"pid": proc.pid, "host": self.host}

    def _exited(self, token: str, module_id: str, proc: ManagedProcess) -> None:
        with self.lock:
            self.procs.pop(token, None)
        self.events.put(ProcessOutput(token=token, id=module_id, exited=True, returncode=proc.returncode))
        self.log.info("%s (pid %d) exited with code %s", module_id, proc.pid, proc.returncode)

    def stop_process(self, token: str, timeout: float) -> bool:
        """Returns at once (a slow stop must not hold up other requests); the exit follows as an event."""
        with self.lock:
            proc = self.procs.get(str(token))
        if proc is None:
            return False
        threading.Thread(target=proc.stop, args=(float(timeout),), name=f"stop:{proc.label}", daemon=True).start()
        return True

    def ps(self) -> list[dict[str, Any]]:
        with self.lock:
            procs = dict(self.procs)
        return [{"token": t, "id": p.label, "pid": p.pid, "uptime": round(p.uptime(), 3)} for t, p in procs.items()]

    def logs(self, module_id: str, lines: int = 100) -> list[str]:
        path = self.log_dir / f"{_chunk(module_id, 'module id')}.log"
        if not path.is_file():
            raise RpcError(f"host {self.host}: no log {path}")
        with path.open(encoding="utf-8", errors="replace") as f:
            return [line.rstrip("\n") for line in deque(f, maxlen=int(lines))]

    def status(self) -> dict[str, Any]:
        return {"host": self.host, "listen": list(self.node.settings.listen), "processes": len(self.procs)}

    def close(self) -> None:
        """Stops what is still running, all at once, then whatever a process left behind."""
        with self.lock:
            procs = list(self.procs.values())
        stoppers = [threading.Thread(target=p.stop, args=(2.0,)) for p in procs]
        for t in stoppers:
            t.start()
        for t in stoppers:
            t.join()
        end_processes(psutil.Process().children(recursive=True), timeout=1.0)


def agent(
    host: str = typer.Option(socket.gethostname(), help="this host's name in app files (`host:`)"),
    connect: Optional[str] = typer.Option(None, help="the supervisor's router (env CGDA_CONNECT; "
                                                     "default tcp/127.0.0.1:7447)", show_default=False),
    listen: str = typer.Option(DEFAULT_LISTEN, help="this agent's router, which the processes it starts connect to; "
                                                    "loopback unless other hosts' modules must reach it directly"),
    namespace: Optional[str] = typer.Option(None, help="the app's Zenoh namespace (env CGDA_NAMESPACE)",
                                            show_default=False),
    config: Optional[Path] = typer.Option(None, help="Zenoh config file: TLS, user/password, ACL", show_default=False),
    log_dir: Optional[Path] = typer.Option(None, help="where process logs are kept (default runs/agent-HOST)",
                                           show_default=False),
) -> None:
    """Start, watch and stop modules on this host for a supervisor on another (`host:` in app files)."""
    flags = {"--host": host, "--connect": connect, "--listen": listen, "--namespace": namespace,
             "--config": config, "--log-dir": log_dir}
    raise typer.Exit(Agent.main([word for flag, value in flags.items() if value is not None
                                 for word in (flag, str(value))]))


if __name__ == "__main__":
    raise SystemExit(Agent.main())
