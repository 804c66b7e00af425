"""How fast the rollout pool recovers from a worker that dies mid-batch (shared/contracts/rollouts.py).

Three rollout workers (real `modules.rollout_worker` processes) serve a pool as the planner uses it.
Each round runs a batch, SIGKILLs one worker as soon as it holds a chunk, and measures
- kill → re-sent: until the dead worker's chunk is handed to another worker;
- kill → done: until the batch is complete (its results are checked against the round's batch
  with every worker alive);
- batch: the same batch with every worker alive, for scale;
- idle kill → next batch done: another worker is SIGKILLed between batches and the next batch run
  at once (before the pool watched liveliness, a request to the vanished key waited the whole
  reply timeout, 30 s, for a server to appear);
then replaces the dead workers with fresh ones. Each line of the log says how the loss was seen:
`vanished` (its liveliness token went away) or `did not answer` (the request ended without a
reply). Figures: median [min-max] over the rounds, in ms.

    .venv/bin/python benchmarks/rollout_failover.py [--rounds 7] [--batch 384] [--substeps 40]
"""
from __future__ import annotations

import argparse
import logging
import os
import statistics
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from shared.bus import BusSettings, Node, free_endpoint                    # noqa: E402
from shared.contracts.rollouts import RolloutPool, RolloutReply, RolloutRequest  # noqa: E402


class Lines(logging.Handler):
    """The pool's warnings, to tell which way each loss was seen."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append(record.getMessage())


def summary(values: list[float]) -> str:
    return f"{statistics.median(values) * 1e3:8.1f} [{min(values) * 1e3:.1f}-{max(values) * 1e3:.1f}]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--batch", type=int, default=384, help="trajectories per batch (16 points, 3 joints)")
    ap.add_argument("--substeps", type=int, default=40, help="samples per segment: how long a chunk takes")
    ap.add_argument("--workers", type=int, default=3)
    args = ap.parse_args()

    endpoint, namespace = free_endpoint(), f"bench-{uuid.uuid4().hex[:6]}"
    router = Node("bench-router", BusSettings(mode="router", listen=(endpoint,), connect=(), namespace=namespace),
                  presence=False)
    node = Node("bench", BusSettings(connect=(endpoint,), namespace=namespace))
    lines = Lines()
    node.log.addHandler(lines)
    presence = node.watch_presence()
    env = {**os.environ, **node.settings.to_env(), "PYTHONPATH": str(ROOT)}
    procs: dict[str, subprocess.Popen[bytes]] = {}
    names = iter(f"w{i}" for i in range(10_000))

    def spawn() -> str:
        name = next(names)
        procs[name] = subprocess.Popen([sys.executable, "-m", "modules.rollout_worker", "--name", name], env=env,
                                       cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return name

    request = RolloutRequest(part="rightArm", joints=[0, 1, 3], start=np.zeros(6), substeps=args.substeps,
                             points=np.random.default_rng(7).uniform(-20, 20, (args.batch, 16, 3)))
    resent: list[float] = []
    done: list[float] = []
    batch: list[float] = []
    idle_done: list[float] = []
    seen: list[str] = []
    try:
        for _ in range(args.workers):
            spawn()
        for r in range(args.rounds):
            alive = [n for n, p in procs.items() if p.poll() is None]
            if not presence.wait(lambda a: set(alive) <= a, 60):
                raise RuntimeError(f"workers {sorted(set(alive) - presence.alive)} did not come up within 60 s")
            pool = RolloutPool(node, refresh=3600.0)
            deadline = time.monotonic() + 10
            while len(pool.workers()) < len(alive) and time.monotonic() < deadline:
                pool._looked_up = -float("inf")      # a fresh worker's @meta may lag its token
                time.sleep(0.05)
            t0 = time.perf_counter()
            expected = pool.run(request)
            batch.append(time.perf_counter() - t0)

            victim = alive[r % len(alive)]
            key = f"teoSim/rollout/{victim}"
            result: list[RolloutReply] = []
            runner = threading.Thread(target=lambda: result.append(pool.run(request)), daemon=True)
            runner.start()
            while (d := pool._dispatch) is None or key not in d.assigned:
                time.sleep(0.0005)
            chunk = d.assigned[key]
            n_lines = len(lines.lines)
            procs[victim].kill()
            t_kill = time.perf_counter()
            while not any(w != key and i == chunk for w, i in list(d.assigned.items())) and chunk not in d.done:
                time.sleep(0.0005)
            resent.append(time.perf_counter() - t_kill)
            runner.join(120)
            done.append(time.perf_counter() - t_kill)
            if not result or not np.allclose(result[0].xyz, expected.xyz):
                raise RuntimeError(f"round {r}: the batch after the kill did not give the same rollouts")
            seen += ["vanished" if "vanished" in line else "did not answer"
                     for line in lines.lines[n_lines:] if "re-dispatched" in line]
            procs[victim].wait()

            idle = alive[(r + 1) % len(alive)]
            procs[idle].kill()
            t_kill = time.perf_counter()
            again = pool.run(request)
            idle_done.append(time.perf_counter() - t_kill)
            if not np.allclose(again.xyz, expected.xyz):
                raise RuntimeError(f"round {r}: the batch after the idle kill did not give the same rollouts")
            procs[idle].wait()
            spawn()
            spawn()
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
        for p in procs.values():
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        node.close()
        router.close()
    print(f"rollout failover: {args.workers} workers, batches of {args.batch} × 16 points, substeps "
          f"{args.substeps}, {args.rounds} rounds; ms, median [min-max]")
    print(f"  batch, all alive             {summary(batch)}")
    print(f"  kill -> chunk re-sent        {summary(resent)}")
    print(f"  kill -> batch done           {summary(done)}")
    print(f"  idle kill -> next batch done {summary(idle_done)}")
    print(f"  loss seen as: {', '.join(f'{k} ×{seen.count(k)}' for k in sorted(set(seen)))}")


if __name__ == "__main__":
    main()
