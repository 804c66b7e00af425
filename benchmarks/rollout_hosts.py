"""Rollout throughput with workers behind a second Zenoh router (another host's `cgda agent`) against
workers on the supervisor's own router, with 1, 2 and 4 workers, in the same run.

A router stands for the supervisor's; a `cgda agent` process holds the second router, linked to
it, and starts the far workers (each connected to the agent's router, so every request and reply
crosses both routers); the near workers connect to the first router directly. All of it is on
this machine's loopback, so the figure is the cost of the extra hop and of the agent's path, not
of a real network. The pool (shared/contracts/rollouts.py, as the planner uses it) is held to the
first n workers of a side. Rounds interleave every (side, n) so a busy machine slows all alike;
each figure is trajectories/s of batches of PAINT-like trajectories (16 points, 3 joints) over
`--seconds`, and ratios are per round: median [min-max]. Beside it, the CPU the workers got
(cores) and trajectories per worker CPU-second: on a machine shared with other jobs the workers'
share of the cores caps the ratios, while the per-CPU-second figure shows what the path costs.
Target: 2 workers behind the second router >= 1.5x one, for batches of 256.

    .venv/bin/python benchmarks/rollout_hosts.py [--batch 256] [--rounds 5] [--seconds 0.5]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import numpy as np
import psutil

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from modules.supervisor.process import end_processes              # noqa: E402
from shared.bus import BusSettings, Node, free_endpoint            # noqa: E402
from shared.contracts import keys                                  # noqa: E402
from shared.contracts.agent import AgentClient                     # noqa: E402
from shared.contracts.rollouts import RolloutPool, RolloutRequest  # noqa: E402

COUNTS = (1, 2, 4)
SIDES = ("near", "far")


class FixedPool(RolloutPool):
    """The pool over the given workers only, so one side and one count are measured at a time."""

    def __init__(self, node: Node, workers: list[str]) -> None:
        super().__init__(node)
        self._fixed = workers

    def workers(self) -> list[str]:
        return self._fixed


class Hosts:
    """A first router with near workers, and an agent (second router) that starts the far ones."""

    def __init__(self, workers: int) -> None:
        self.endpoint, self.namespace = free_endpoint(), f"bench-{uuid.uuid4().hex[:6]}"
        self.router = Node("bench-router", BusSettings(mode="router", listen=(self.endpoint,), connect=(),
                                                       namespace=self.namespace), presence=False)
        self.node = Node("bench", BusSettings(connect=(self.endpoint,), namespace=self.namespace))
        self.presence = self.node.watch_presence()
        self.near: list[subprocess.Popen[bytes]] = []
        self.logs = tempfile.TemporaryDirectory(prefix="rollout-hosts-")   # the agent's, removed in close()
        self.procs: dict[str, psutil.Process] = {}      # worker name → process, for its CPU time
        self.agent = subprocess.Popen([sys.executable, "-m", "modules.supervisor.agent", "--host", "far", "--listen",
                                       free_endpoint(), "--connect", self.endpoint, "--namespace", self.namespace,
                                       "--log-dir", self.logs.name], cwd=ROOT, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL)
        self.far = AgentClient(self.node, "far", timeout=10.0)
        if not self.far.wait(30):
            raise RuntimeError("the agent did not answer within 30 s")
        env = {**os.environ, **self.node.settings.to_env(), "PYTHONPATH": str(ROOT)}
        for i in range(workers):
            self.near.append(subprocess.Popen([sys.executable, "-m", "modules.rollout_worker", "--name", f"near{i}"],
                                              env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            self.procs[f"near{i}"] = psutil.Process(self.near[-1].pid)
            self.procs[f"far{i}"] = psutil.Process(self.far.spawn(
                f"far{i}", f"far{i}", ["python", "-m", "modules.rollout_worker", "--name", f"far{i}"],
                {"CGDA_NAMESPACE": self.namespace}))
        for i in range(workers):
            self._await(f"near{i}")
            self._await(f"far{i}")

    def _await(self, name: str) -> None:
        if not self.presence.wait(lambda alive: name in alive, 60):
            raise RuntimeError(f"{name} did not come up within 60 s")

    def workers(self, side: str, n: int) -> list[str]:
        return [keys.rollout_worker("teoSim", f"{side}{i}") for i in range(n)]

    def close(self) -> None:
        end_processes([psutil.Process(p.pid) for p in self.near if p.poll() is None], timeout=5)
        end_processes([psutil.Process(self.agent.pid)], timeout=10)   # it stops the far workers first
        for p in (*self.near, self.agent):
            p.wait()
        self.node.close()
        self.router.close()
        self.logs.cleanup()


def cpu(procs: list[psutil.Process]) -> float:
    return sum(sum(p.cpu_times()[:2]) for p in procs)


def rate(pool: RolloutPool, request: RolloutRequest, seconds: float, workers: list[psutil.Process]
         ) -> tuple[float, float]:
    """Trajectories per second of `request` sent again and again for `seconds`, and the cores
    the workers used meanwhile."""
    done, t0, c0 = 0, time.perf_counter(), cpu(workers)
    while (elapsed := time.perf_counter() - t0) < seconds:
        pool.run(request)
        done += len(request.points)
    return done / elapsed, (cpu(workers) - c0) / elapsed


def ratio_text(numerator: list[float], denominator: list[float]) -> str:
    r = np.array(numerator) / np.array(denominator)
    return f"{np.median(r):.2f}x [{r.min():.2f}-{r.max():.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--batch", type=int, nargs="+", default=[256], help="trajectories per batch")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=0.5, help="measuring time of each figure")
    args = parser.parse_args()
    hosts = Hosts(max(COUNTS))
    try:
        pools = {(side, n): FixedPool(hosts.node, hosts.workers(side, n)) for side in SIDES for n in COUNTS}
        rng = np.random.default_rng(0)
        print(f"{os.cpu_count()} cores; workers: {max(COUNTS)} near (first router), {max(COUNTS)} far "
              f"(behind the agent's router); {args.rounds} interleaved rounds of {args.seconds:g} s per figure")
        for batch in args.batch:
            request = RolloutRequest(part="rightArm", joints=[0, 1, 3], start=np.zeros(6),
                                     points=rng.uniform(-20, 20, (batch, 16, 3)))
            for pool in pools.values():                      # warm-up: first queries, routes
                pool.run(request)
            rates: dict[tuple[str, int], list[float]] = {k: [] for k in pools}
            cores: dict[tuple[str, int], list[float]] = {k: [] for k in pools}
            agent = [psutil.Process(hosts.agent.pid)]
            agent_cpu, t0 = cpu(agent), time.perf_counter()
            for _ in range(args.rounds):
                for (side, n), pool in pools.items():
                    r, c = rate(pool, request, args.seconds, [hosts.procs[f"{side}{i}"] for i in range(n)])
                    rates[side, n].append(r)
                    cores[side, n].append(c)
            agent_share = (cpu(agent) - agent_cpu) / (time.perf_counter() - t0)
            print(f"\nbatches of {batch} trajectories: trajectories/s, median [min-max] over rounds")
            for side in SIDES:
                cells = "  ".join(f"{n} worker{'s' if n > 1 else ' '} {np.median(rates[side, n]):7.0f} "
                                  f"[{min(rates[side, n]):.0f}-{max(rates[side, n]):.0f}]" for n in COUNTS)
                print(f"  {side:<4}  {cells}")
                print("        workers' cores: " + "  ".join(f"{n}: {np.median(cores[side, n]):.2f}" for n in COUNTS))
            per_cpu = {k: [r / c for r, c in zip(rates[k], cores[k])] for k in pools}
            for n in COUNTS:
                print(f"  far / near, {n} worker{'s' if n > 1 else ''}: {ratio_text(rates['far', n], rates['near', n])}; "
                      f"per worker CPU-second {ratio_text(per_cpu['far', n], per_cpu['near', n])}")
            print(f"  the agent (second router) used {agent_share:.3f} cores on average")
            for side in SIDES:
                for n in COUNTS[1:]:
                    target = " (target >= 1.5x)" if side == "far" and n == 2 and batch == 256 else ""
                    print(f"  {side}, {n} workers / 1: {ratio_text(rates[side, n], rates[side, 1])}{target}")
    finally:
        hosts.close()


if __name__ == "__main__":
    main()
