"""Time from a module's SIGKILL to serving again, under the supervisor's restart policy.

Each round runs `apps/demo_bus.yaml` (the simulator and the controller manager on the sim back end,
both `restart: on-failure` with the default 0.5 s backoff) on a fresh loopback port, SIGKILLs the
controller manager, waits until it serves again, then does the same to the simulator. Serving again
is the readiness the app declares: a new sample on each of the module's `ready.keys` and an answer
to `help` on each of its `ready.queryables` (the simulator's own `teoSim/sim/rpc` too). Each kill is
its module's first in the app, so the restart waits the first backoff delay; the ladder's further
delays (doubling while the module fails within 30 s of its start) are printed beside, not measured.

The time is split with the supervisor's log: detect (kill → the exit is logged), backoff (→ the
new process is started) and start (→ serving: the interpreter, imports, configure, first sample).
Rounds alternate a quiet machine and one busy process per core beside the app (`--hogs`, ended by
pid), so both are measured under the same conditions. Target: p95 ≤ 2 s over 10 kills per module.

    .venv/bin/python benchmarks/restart_latency.py [--kills 10] [--hogs 2|0]
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from datetime import datetime
from pathlib import Path

import numpy as np
import psutil
import zenoh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from modules.supervisor.app import load_app                              # noqa: E402
from modules.supervisor.process import end_processes                      # noqa: E402
from shared.bus import BusSettings, Node, free_endpoint                   # noqa: E402
from shared.contracts.supervisor import SupervisorClient                  # noqa: E402

APP = ROOT / "apps" / "demo_bus.yaml"
EXTRA_QUERYABLES = {"sim": ["teoSim/sim/rpc"]}
"""Served by the module though its app does not wait for it: asked too, so "serving" means all of it."""
IN_FLIGHT = 0.1
"""Seconds after the kill within which a sample may still be the dead process's (none can be the new one's)."""


def spin() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)        # ended by pid: quietly, no traceback
    while True:
        pass


def log_times(log: Path, text: str) -> list[float]:
    """Wall times of the supervisor.log lines containing `text` (its `asctime`, local time, ms)."""
    out = []
    for line in log.read_text().splitlines():
        if text in line:
            out.append(datetime.strptime(line[:23], "%Y-%m-%d %H:%M:%S,%f").timestamp())
    return out


class Watch:
    """Arrival times of samples on the module's ready keys, and answers to `help` on its queryables."""

    def __init__(self, node: Node, keys: list[str], queryables: list[str]) -> None:
        self.session, self.queryables = node.session, queryables
        self.arrivals: dict[str, list[float]] = {k: [] for k in keys}
        self._subs = [self.session.declare_subscriber(k, lambda _s, k=k: self.arrivals[k].append(time.time()))
                      for k in keys]

    def _answers(self, key: str) -> bool:
        replies = self.session.get(key, payload="help", encoding=zenoh.Encoding("text/plain"), timeout=0.3)
        return any(True for _ in replies)

    def serving_again(self, killed: float, timeout: float) -> float | None:
        """Wall time at which every key had a sample and every queryable answered after the kill."""
        answered: dict[str, float] = {}
        deadline = time.monotonic() + timeout
        time.sleep(IN_FLIGHT)
        while time.monotonic() < deadline:
            for key in self.queryables:
                if key not in answered and self._answers(key):
                    answered[key] = time.time()
            fresh = [next((t for t in ts if t > killed + IN_FLIGHT), None) for ts in self.arrivals.values()]
            if len(answered) == len(self.queryables) and None not in fresh:
                return max([*answered.values(), *fresh])
            time.sleep(0.02)
        return None

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()


def one_round(out: Path) -> dict[str, dict[str, float]]:
    """One app run: each module killed once (controller manager first); its phases in seconds."""
    app = load_app(APP)
    endpoint, namespace = free_endpoint(), f"bench{uuid.uuid4().hex[:8]}"
    run_dir = out / f"run-{uuid.uuid4().hex[:6]}"
    sup = subprocess.Popen([sys.executable, "-m", "modules.supervisor", str(APP), "--run-dir", str(run_dir),
                            "--listen", endpoint, "--namespace", namespace], cwd=ROOT,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ready = threading.Event()
    threading.Thread(target=lambda: [ready.set() for line in sup.stdout if "modules ready" in line],
                     daemon=True).start()
    result: dict[str, dict[str, float]] = {}
    try:
        if not ready.wait(120):
            raise RuntimeError(f"the app did not start; see {run_dir}")
        settings = BusSettings(mode="client", connect=(endpoint,), listen=(), namespace=namespace, connect_timeout=10)
        with Node("bench", settings, presence=False) as node:
            supervisor = SupervisorClient(node, timeout=5)
            for module_id in ("control", "sim"):
                spec = app.module(module_id)
                watch = Watch(node, list(spec.ready.keys), [*spec.ready.queryables, *EXTRA_QUERYABLES.get(module_id, [])])
                time.sleep(0.5)                       # the subscriptions reach the router
                pid = supervisor.status().module(module_id).pid
                killed = time.time()
                os.kill(pid, signal.SIGKILL)
                back = watch.serving_again(killed, 60)
                watch.close()
                if back is None:
                    raise RuntimeError(f"{module_id} not serving again within 60 s; see {run_dir}")
                log = run_dir / "supervisor.log"
                exited = [t for t in log_times(log, f"{module_id} exited with code 137") if t >= killed - 0.01][0]
                started = [t for t in log_times(log, f"started {module_id} (pid") if t >= exited][0]
                result[module_id] = {"total": back - killed, "detect": max(0.0, exited - killed),
                                     "backoff": started - exited, "start": back - started}
    finally:
        sup.send_signal(signal.SIGINT)
        try:
            sup.wait(30)
        except subprocess.TimeoutExpired:
            sup.kill()
            sup.wait()
    return result


def summary(values: list[float]) -> str:
    a = np.array(values)
    return f"p50 {np.percentile(a, 50):.2f}  p95 {np.percentile(a, 95):.2f}  max {a.max():.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kills", type=int, default=10, help="kills per module and configuration")
    parser.add_argument("--hogs", type=int, default=os.cpu_count() or 1, help="busy processes in the loaded "
                                                                             "rounds (0: quiet rounds only)")
    args = parser.parse_args()
    out = Path(tempfile.mkdtemp(prefix="restart-latency-"))
    configurations = ["quiet"] + (["loaded"] if args.hogs else [])
    phases: dict[str, dict[str, dict[str, list[float]]]] = {c: {} for c in configurations}
    for k in range(args.kills):
        for configuration in configurations:     # interleaved: both see the same drift of the machine
            hogs = [multiprocessing.Process(target=spin, daemon=True)
                    for _ in range(args.hogs if configuration == "loaded" else 0)]
            for h in hogs:
                h.start()
            try:
                for module_id, times in one_round(out).items():
                    for phase, value in times.items():
                        phases[configuration].setdefault(module_id, {}).setdefault(phase, []).append(value)
            finally:
                end_processes([psutil.Process(h.pid) for h in hogs if h.pid is not None], timeout=2)
            print(f"round {k + 1}/{args.kills} {configuration}: " + "  ".join(
                f"{m} {p['total'][-1]:.2f} s" for m, p in phases[configuration].items()), flush=True)
    backoff = load_app(APP).module("sim").backoff_delays()
    print(f"\nSIGKILL → serving again, {args.kills} kills per module (s; logs in {out}); "
          f"target p95 ≤ 2 s; busy processes in loaded rounds: {args.hogs}")
    for configuration, modules in phases.items():
        for module_id, p in modules.items():
            met = "met" if np.percentile(p["total"], 95) <= 2.0 else "NOT met"
            print(f"{configuration:6s} {module_id:8s} total {summary(p['total'])}  ({met})")
            print(f"{'':15s} detect {summary(p['detect'])} | backoff {summary(p['backoff'])} | "
                  f"start {summary(p['start'])}")
    print(f"backoff ladder of quick repeated failures (s): {', '.join(f'{d:g}' for d in backoff)} "
          f"(a module that ran 30 s before failing starts it again)")


if __name__ == "__main__":
    main()
