"""The supervisor: holds the app's Zenoh router, starts modules in dependency order, waits until
each is ready (liveliness, samples, answers — never sleeps), restarts by policy and stops
everything in reverse order.

All process changes happen on the main thread, fed by one queue: exits (from watcher threads),
`restart`/`stop` requests (from the RPC worker) and signals. So no two threads ever race to
start or stop the same module.
"""
from __future__ import annotations

import logging
import os
import queue
import signal
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any, TextIO

import msgspec
import psutil
import zenoh
import zenoh.ext as zext

from modules.supervisor.app import BACKOFF_MAX, App, ModuleSpec
from modules.supervisor.gate import gate_key
from modules.supervisor.process import Console, ManagedProcess, become_subreaper, end_processes
from modules.supervisor.remote import AgentLink, RemoteProcess
from shared.bus import BusSettings, Node, Presence, RpcError, Vocabulary
from shared.contracts import keys
from shared.contracts.supervisor import ACTIVE, SUPERVISOR_NAME, AppStatus, ModuleStatus, State

EXIT_GAVE_UP = 1
"""The app's exit code when `on_give_up: stop-app` ends it for a module other than `main`."""


class StartError(RuntimeError):
    """The app could not start: a module failed to launch, exited early or was not ready in time."""


@dataclass
class Child:
    """A module of the app and what happened to it so far."""
    spec: ModuleSpec
    env: dict[str, str]
    log_file: Path
    proc: ManagedProcess | RemoteProcess | None = None
    state: State = "pending"
    restarts: int = 0
    last_exit: int | None = None
    delay: float = 0.0
    restart_at: float | None = None
    policy_restarts: deque[float] = field(init=False)   # when the last max_restarts policy restarts were decided
    gave_up: str | None = None

    def __post_init__(self) -> None:
        self.policy_restarts = deque(maxlen=self.spec.max_restarts)

    def in_window(self, now: float) -> int:
        """Policy restarts within the last `restart_window` s: the sliding window's count (a snapshot,
        so the RPC thread may read it while the main thread appends)."""
        return sum(1 for t in list(self.policy_restarts) if t >= now - self.spec.restart_window)


class ReadyCheck:
    """What a module still owes before it counts as started (see `Ready` in the app file).

    A queryable is asked `help` as plain text, which every word RPC answers; any reply, even an
    error from a typed server, shows that it serves."""

    def __init__(self, session: zenoh.Session, spec: ModuleSpec, presence: Presence,
                 wake: threading.Event) -> None:
        self._name = spec.id if spec.ready.presence else None
        self._presence, self._wake = presence, wake
        self._seen = {key: False for key in spec.ready.keys}
        self._subs = [zext.declare_advanced_subscriber(
            session, key, partial(self._on_sample, key),
            history=zext.HistoryConfig(detect_late_publishers=True, max_samples=1)) for key in spec.ready.keys]
        self._queriers = {key: session.declare_querier(key, timeout=0.5) for key in spec.ready.queryables}
        self._answered: set[str] = set()

    def _on_sample(self, key: str, _sample: zenoh.Sample) -> None:
        self._seen[key] = True
        self._wake.set()

    def missing(self) -> list[str]:
        out = [f"presence @alive/{self._name}"] if self._name and self._name not in self._presence.alive else []
        out += [f"a sample on {key}" for key, seen in self._seen.items() if not seen]
        for key, querier in self._queriers.items():
            if key not in self._answered and querier.matching_status.matching and \
                    any(True for _ in querier.get(payload="help", encoding=zenoh.Encoding("text/plain"))):
                self._answered.add(key)
            if key not in self._answered:
                out.append(f"an answer on {key}")
        return out

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        for querier in self._queriers.values():
            querier.undeclare()


class _ConsoleHandler(logging.Handler):
    def __init__(self, console: Console) -> None:
        super().__init__()
        self._console = console

    def emit(self, record: logging.LogRecord) -> None:
        self._console.line(SUPERVISOR_NAME, self.format(record))


class Supervisor:
    """Runs one app until its main module ends, a signal or a `stop` request; `run()` is the exit code."""

    def __init__(self, app: App, run_dir: Path, out: TextIO = sys.stdout) -> None:
        self.app, self.run_dir = app, run_dir
        self.settings = BusSettings(mode="router", listen=(app.zenoh.listen,), connect=(),
                                    namespace=app.zenoh.namespace, config_file=app.zenoh.config,
                                    prefix=app.prefix)
        self.console = Console(out)
        self.log = logging.getLogger(SUPERVISOR_NAME)
        self.children = {m.id: Child(m, self._env_for(m), run_dir / "logs" / f"{m.id}.log") for m in app.modules}
        self.order = [m.id for batch in app.start_batches() for m in batch]
        self._gates: list[zenoh.LivelinessToken] = []   # held for the app's life: a restart passes at once
        self._events: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()   # put() is signal-safe
        self._wake = threading.Event()
        self._stop_requested = False
        self._agents: dict[str, AgentLink] = {}
        self.node: Node
        self.presence: Presence

    def _env_for(self, spec: ModuleSpec) -> dict[str, str]:
        """A local module gets this environment, pointed at our router; one on another host gets only
        the app's part, which its agent lays over its own environment and points at its own router."""
        bus = replace(self.settings, mode="peer", connect=self.settings.listen, listen=("tcp/127.0.0.1:0",),
                      prefix=spec.prefix or self.app.prefix).to_env()
        own = {k: str(v).lower() if isinstance(v, bool) else str(v) for k, v in spec.env.items()}
        # CGDA_APP: the run folder's copy of the app file, what ran (reports record it as provenance)
        run = {"PYTHONUNBUFFERED": "1", "CGDA_APP": str((self.run_dir / "app.yaml").resolve())}
        if spec.host is not None:
            return {**{k: v for k, v in bus.items() if k not in ("CGDA_CONNECT", "CGDA_LISTEN")}, **run, **own}
        return {**os.environ, **bus, **run, **own}

    # -- the whole run ---------------------------------------------------------------------------
    def run(self) -> int:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        handlers = [_ConsoleHandler(self.console), logging.FileHandler(self.run_dir / "supervisor.log")]
        handlers[1].setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
        for h in handlers:
            self.log.addHandler(h)
        self.log.setLevel(logging.INFO)
        self.log.propagate = False
        previous = {sig: signal.signal(sig, self._on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
        become_subreaper()
        try:
            return self._run()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            for h in handlers:
                self.log.removeHandler(h)
                h.close()

    def _run(self) -> int:
        try:
            self.node = Node(SUPERVISOR_NAME, self.settings)
        except ConnectionError as exc:
            self.log.error("%s", exc)
            return 1
        try:
            self.presence = self.node.watch_presence()
            self.node.serve(keys.module_rpc(SUPERVISOR_NAME), self._vocabulary())
            ns = self.app.zenoh.namespace
            self.log.info("app %s: router on %s%s; attach with --connect %s%s; logs in %s", self.app.name,
                          self.app.zenoh.listen, f", namespace {ns}" if ns else "", self.app.zenoh.listen,
                          f" --namespace {ns}" if ns else "", self.run_dir)
            try:
                if not self._start_all():
                    return 0
            except StartError as exc:
                self.log.error("start failed: %s", exc)
                return 1
            self.log.info("all %d modules ready", len(self.children))
            return self._serve()
        finally:
            self._stop_all()
            for link in self._agents.values():
                link.close()
            self.node.close()
            self._sweep()

    def _on_signal(self, signum: int, _frame: object) -> None:
        """Only signal-safe steps: a flag (seen by the readiness loop within 20 ms) and a
        SimpleQueue put (seen by the run loop); taking a lock here could deadlock the main thread."""
        self._stop_requested = True
        self._events.put(("stop", 0))

    # -- starting ----------------------------------------------------------------------------------
    def _start_all(self) -> bool:
        """Spawns each module as soon as every module it needs is ready, not when a whole tier is, so
        independent branches of the dependency graph start side by side; False when a stop came first."""
        checks: dict[str, ReadyCheck] = {}
        try:
            return self._await_ready(checks)
        finally:
            for check in checks.values():
                check.close()

    def _spawn(self, child: Child) -> None:
        spec = child.spec
        try:
            if spec.host is None:
                child.proc = ManagedProcess(spec.id, spec.argv(), child.env, child.log_file, self.console, self._on_exit)
            else:
                child.proc = self._agent(spec.host).spawn(spec.id, spec.argv(python="python"), child.env,
                                                          child.log_file, self.console, self._on_exit)
        except (OSError, RpcError) as exc:
            raise StartError(str(exc) if isinstance(exc, OSError) else f"{spec.id}: {exc}") from None
        child.state, child.restart_at = "starting", None
        self.log.info("started %s%s (pid %d)", spec.id, f" on {spec.host}" if spec.host else "", child.proc.pid)

    def _agent(self, host: str) -> AgentLink:
        """The link to `host`'s agent, made when a module there first starts."""
        if host not in self._agents:
            self._agents[host] = AgentLink(self.node, host, self.app.hosts[host].timeout)
        return self._agents[host]

    def _await_ready(self, checks: dict[str, ReadyCheck]) -> bool:
        """Until every module is ready: starts (in file order) each module whose needs are all ready —
        spawns it, or opens the gate of a `spawn: early` one spawned at once — and checks each against
        its own `ready`, timed from the moment its needs were ready."""
        for spec in self.app.modules:
            if spec.spawn == "early":
                self._spawn_checked(spec, checks)
        since: dict[str, float] = {}       # when each module's needs were ready: its readiness clock
        ready: set[str] = set()
        while len(ready) < len(self.children):
            if self._stop_requested:
                return False
            for spec in [s for s in self.app.modules if s.id not in since and ready.issuperset(s.needs)]:
                if spec.spawn == "early":
                    self._gates.append(self.node.session.liveliness().declare_token(gate_key(spec.id)))
                    self.log.info("%s may start: its needs are ready", spec.id)
                else:
                    self._spawn_checked(spec, checks)
                since[spec.id] = time.monotonic()
            became_ready = False
            for module_id in [i for i in checks if i not in ready]:
                child = self.children[module_id]
                spec = child.spec
                assert child.proc is not None
                waiting = [n for n in spec.needs if n not in ready]      # an early module at its gate
                missing = [f"{', '.join(waiting)} to be ready"] if waiting else checks[module_id].missing()
                if not missing:
                    ready.add(module_id)
                    became_ready = True
                    child.state = "running"
                    self.log.info("%s ready after %.2f s", module_id, time.monotonic() - since[module_id])
                elif not child.proc.running:
                    raise StartError(f"{module_id} exited with code {child.proc.returncode} before it was ready "
                                     f"(waiting for {', '.join(missing)}); see {child.log_file}")
                elif module_id in since and time.monotonic() - since[module_id] > spec.ready.timeout:
                    raise StartError(f"{module_id} not ready within {spec.ready.timeout:g} s: still waiting for "
                                     f"{', '.join(missing)}; see {child.log_file}")
            if not became_ready:            # a module that became ready may unblock others at once
                self._wake.wait(0.02)
                self._wake.clear()
        return True

    def _spawn_checked(self, spec: ModuleSpec, checks: dict[str, ReadyCheck]) -> None:
        """Spawns a module with its readiness check declared first, so no first sample is missed."""
        checks[spec.id] = ReadyCheck(self.node.session, spec, self.presence, self._wake)
        self._spawn(self.children[spec.id])

    # -- running -----------------------------------------------------------------------------------
    def _on_exit(self, proc: ManagedProcess) -> None:
        self._events.put(("exit", proc))
        self._wake.set()

    def _serve(self) -> int:
        while True:
            due = [c.restart_at for c in self.children.values() if c.restart_at is not None]
            timeout = min([1.0] + [max(0.0, t - time.monotonic()) for t in due])
            try:
                kind, arg = self._events.get(timeout=timeout)
            except queue.Empty:
                kind, arg = "tick", None
            if kind == "stop":
                self.log.info("stopping the app")
                return arg
            if kind == "exit" and (code := self._handle_exit(arg)) is not None:
                return code
            if kind == "restart":
                if (code := self._restart(self.children[arg], reason="on request")) is not None:
                    return code
            for child in self.children.values():
                if child.restart_at is not None and child.restart_at <= time.monotonic():
                    if (code := self._restart(child, reason=f"after {child.delay:.2g} s backoff")) is not None:
                        return code

    def _handle_exit(self, proc: ManagedProcess) -> int | None:
        """Applies the restart policy to an exit; returns the app's exit code when the app ends."""
        child = next((c for c in self.children.values() if c.proc is proc), None)
        if child is None or child.state == "stopping":
            return None                     # an old process, or one we are stopping on purpose
        spec = child.spec
        returncode = 1 if proc.returncode is None else proc.returncode
        code = child.last_exit = exit_status(returncode)
        if spec.wants_restart(returncode):
            return self._schedule_restart(child, f"exited with code {code}", quick=proc.uptime() < BACKOFF_MAX)
        child.state = "exited" if code == 0 else "failed"
        self.log.log(logging.INFO if code == 0 else logging.ERROR, "%s exited with code %d", spec.id, code)
        if code != 0:
            self._mark_dependents(child)
        return self._app_end(child, code)

    def _schedule_restart(self, child: Child, what: str, quick: bool) -> int | None:
        """A restart after the backoff while the sliding window's budget lasts; else the app file's
        `on_give_up`. Returns the app's exit code when that ends the app."""
        spec, now = child.spec, time.monotonic()
        used = child.in_window(now)
        if used >= spec.max_restarts:
            return self._give_up(child, f"{what}: {used} restarts within {spec.restart_window:g} s spent the "
                                        f"budget (max_restarts {spec.max_restarts})")
        child.delay = min(child.delay * 2, BACKOFF_MAX) if quick and child.delay else spec.backoff
        child.policy_restarts.append(now)
        child.restart_at, child.state = now + child.delay, "backoff"
        self.log.warning("%s %s; restart %d of %d within %g s, in %.2g s", spec.id, what, used + 1,
                         spec.max_restarts, spec.restart_window, child.delay)
        return None

    def _give_up(self, child: Child, why: str) -> int | None:
        """The policy stops restarting `child`: it is failed, logged, shown in `status` with the reason,
        and either ends the app (stop-app, or it is `main`) or leaves it running with its dependents marked."""
        spec = child.spec
        child.state, child.restart_at, child.gave_up = "failed", None, why
        code = child.last_exit or EXIT_GAVE_UP
        if spec.id == self.app.main:
            self.log.error("%s %s; main module: stopping the app with its exit code %d", spec.id, why, code)
            return code
        if spec.on_give_up == "stop-app":
            self.log.error("%s %s; on_give_up stop-app: stopping the app with exit code %d", spec.id, why,
                           EXIT_GAVE_UP)
            return EXIT_GAVE_UP
        self.log.error("%s %s; on_give_up mark-failed: marked failed, the app goes on", spec.id, why)
        self._mark_dependents(child)
        return self._app_end(child, code)

    def _failed_needs(self, module_id: str) -> list[str]:
        """The modules `module_id` needs, directly or through others, that are failed."""
        seen: list[str] = []
        todo = list(self.children[module_id].spec.needs)
        while todo:
            need = todo.pop(0)
            if need not in seen:
                seen.append(need)
                todo.extend(self.children[need].spec.needs)
        return [n for n in seen if self.children[n].state == "failed"]

    def _mark_dependents(self, child: Child) -> None:
        """Says which running modules lost something they need (their `status` rows list it too)."""
        hit = [i for i in self.order if child.spec.id in self._failed_needs(i) and self.children[i].state in ACTIVE]
        if hit:
            self.log.warning("%s failed: %s %s it (status: failed_needs)", child.spec.id, ", ".join(hit),
                             "needs" if len(hit) == 1 else "need")

    def _app_end(self, child: Child, code: int) -> int | None:
        """After `child` ended for good: the app's exit code when that ends the app, else None."""
        spec = child.spec
        if spec.id == self.app.main:
            self.log.info("main module %s ended: stopping the app with its exit code %d", spec.id, code)
            return code
        if not any(c.state in ACTIVE for c in self.children.values()):
            self.log.info("no module left running")
            return 0 if all(c.last_exit == 0 for c in self.children.values()) else 1
        return None

    def _restart(self, child: Child, reason: str) -> int | None:
        """Stops and starts `child`. A start that fails (a program gone, its host's agent lost) is one
        more failure for the policy: retried after the backoff while the budget lasts, else given up."""
        if child.proc is not None and child.proc.running:
            child.state = "stopping"
            child.proc.stop(child.spec.stop_timeout)
        child.restarts += 1
        child.gave_up = None
        self.log.info("restarting %s %s (restart %d)", child.spec.id, reason, child.restarts)
        try:
            self._spawn(child)
        except StartError as exc:
            child.last_exit = EXIT_GAVE_UP
            return self._schedule_restart(child, f"could not start again ({exc})", quick=True)
        return None

    # -- RPC -----------------------------------------------------------------------------------------
    def _vocabulary(self) -> Vocabulary:
        v = Vocabulary(status=self.status)     # the app, its endpoint, every module's state, pid, restarts
        v.add("restart", self._request_restart, help="stop and start one module", args="ID")
        v.add("stop", self._request_stop, help="stop the whole app in reverse order")
        return v

    def status(self) -> dict[str, Any]:
        """`AppStatus` as a plain map (what a word RPC replies); `SupervisorClient.status` reads it typed."""
        return msgspec.to_builtins(AppStatus(
            app=self.app.name, endpoint=self.app.zenoh.listen, namespace=self.app.zenoh.namespace,
            run_dir=str(self.run_dir), main=self.app.main, modules=[self._row(self.children[i]) for i in self.order]))

    def _row(self, child: Child) -> ModuleStatus:
        proc, spec = child.proc, child.spec
        alive = spec.id in self.presence.alive
        state: State = "running" if child.state == "starting" and (alive or not spec.ready.presence) else child.state
        up = proc is not None and proc.running
        return ModuleStatus(id=spec.id, host=spec.host, state=state, alive=alive, restarts=child.restarts,
                            restarts_in_window=child.in_window(time.monotonic()), pid=proc.pid if up else None,
                            last_exit=child.last_exit, uptime=round(proc.uptime(), 3) if up else 0.0,
                            failed_needs=self._failed_needs(spec.id), gave_up=child.gave_up)

    def _request_restart(self, module_id: str) -> str:
        if module_id not in self.children:
            raise RpcError(f"unknown module {module_id!r}; modules: {' '.join(self.order)}")
        self._events.put(("restart", module_id))
        return f"restarting {module_id}"

    def _request_stop(self) -> str:
        self._events.put(("stop", 0))
        return "stopping"

    # -- stopping ------------------------------------------------------------------------------------
    def _stop_all(self) -> None:
        """Reverse start order; each module gets SIGINT, SIGTERM, SIGKILL with its stop_timeout."""
        for module_id in reversed(self.order):
            child = self.children[module_id]
            child.restart_at = None
            if child.proc is None or not child.proc.running:
                child.state = "stopped" if child.state in ACTIVE else child.state
                continue
            child.state = "stopping"
            code = child.proc.stop(child.spec.stop_timeout)
            child.state = "stopped"
            self.log.info("stopped %s (exit code %s)", module_id, code)

    def _sweep(self) -> None:
        """Ends whatever outlived its module (helpers orphaned to us as subreaper)."""
        leftovers = psutil.Process().children(recursive=True)
        if leftovers:
            self.log.warning("ending %d leftover processes: %s", len(leftovers),
                             " ".join(str(p.pid) for p in leftovers))
            end_processes(leftovers, timeout=1.0)


def exit_status(returncode: int | None) -> int:
    """A shell-style exit status: a process killed by signal N counts as 128 + N."""
    if returncode is None:
        return 1
    return returncode if returncode >= 0 else 128 - returncode
