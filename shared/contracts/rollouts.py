"""Rollouts: the request and reply the planner sends to simulator workers, and the pool that
spreads a batch over every live worker (`<prefix>/rollout/<worker>`). The computation itself is in
`shared.sim.rollout`; this contract needs no dartpy.
"""
from __future__ import annotations

import threading
import time
from typing import Annotated

import msgspec
import numpy as np

from shared.bus import NoAnswer, Node, RpcError, message
from shared.bus.codec import unit
from shared.contracts import keys


@message("cgda.RolloutRequest", 1)
class RolloutRequest(msgspec.Struct, kw_only=True):
    """A batch of trajectories of one part: `points[b, t, j]` for joints `joints`."""
    part: str
    joints: list[int]
    points: Annotated[np.ndarray, unit("deg", "(B, T, J)")]
    feature: str = ""                       # "tool", an object name, "" = what the part holds or its tool
    start: Annotated[np.ndarray | None, unit("deg", "(dof,); nil: the live pose at the request")] = None
    substeps: int = 10


@message("cgda.RolloutReply", 1)
class RolloutReply(msgspec.Struct, kw_only=True):
    """What each trajectory of a batch does to the features, point by point."""
    xyz: Annotated[np.ndarray, unit("mm", "(B, T, 3) feature position, root frame")]
    painted: Annotated[np.ndarray, unit("%", "(B, T) of the wall painted after each point")]
    order: list[list[int]]                  # per trajectory, squares in the order painted
    feature: str
    workers: list[str] = msgspec.field(default_factory=list)


def rollout_workers(node: Node, prefix: str = "teoSim") -> list[str]:
    """Keys `<prefix>/rollout/<name>` of every live simulator serving rollouts."""
    base = keys.rollout(prefix) + "/"
    return sorted(k for info in node.live_modules().values()
                  for k in info.get("keys", {}).get("rpc", []) if k.startswith(base))


class RolloutPool:
    """Spreads rollout batches over every live simulator worker, balancing the load.

    A batch is cut into chunks of at least `MIN_CHUNK` trajectories, up to `CHUNKS_PER_WORKER`
    per worker, and each worker takes the next chunk as soon as it has answered the last, so a
    slower worker (another host, a busier core) does less of the batch instead of holding it up.
    A chunk whose worker stops answering goes to another worker; a refused chunk (out of limits,
    wrong shape) fails the batch with the worker's message.

    The worker list is looked up at most every `refresh` seconds (a lookup asks every module for
    its keys, which costs more than a small batch), and at once when a worker stops answering,
    so workers that join or leave are picked up while a search runs.
    """

    MIN_CHUNK = 32
    """A request costs about 1 ms whatever its size (0.12 ms per 16-point trajectory): a smaller
    chunk costs more in requests than it gains in balance."""
    CHUNKS_PER_WORKER = 4
    DISCOVERY = 2.0
    """Seconds to look for workers before a batch fails for want of any."""

    def __init__(self, node: Node, prefix: str = "teoSim", timeout: float = 30.0, refresh: float = 2.0) -> None:
        self.node, self.prefix, self.timeout, self.refresh = node, prefix, timeout, refresh
        self._workers: list[str] = []
        self._looked_up = -float("inf")

    def workers(self) -> list[str]:
        if time.monotonic() - self._looked_up > self.refresh or not self._workers:
            self._workers, self._looked_up = rollout_workers(self.node, self.prefix), time.monotonic()
        return self._workers

    def run(self, request: RolloutRequest) -> RolloutReply:
        """The batch's replies joined in order; raises RpcError when no worker is left to answer."""
        workers = self.workers()
        deadline = time.monotonic() + self.DISCOVERY
        while not workers and time.monotonic() < deadline:   # a young session may not see them yet
            time.sleep(0.05)
            workers = self.workers()
        if not workers:
            raise RpcError(f"no live rollout workers under {self.prefix}/rollout/* within {self.DISCOVERY:g} s")
        n = len(request.points)
        count = 1 if len(workers) == 1 else max(min(len(workers), n),            # every worker gets some,
                                                min(len(workers) * self.CHUNKS_PER_WORKER, n // self.MIN_CHUNK))
        parts = [msgspec.structs.replace(request, points=np.ascontiguousarray(request.points[c]))
                 for c in np.array_split(np.arange(n), count)]
        dispatch = _Dispatch(self.node, parts, self.timeout)
        try:
            replies = dispatch.run(workers[:len(parts)])
        finally:
            if dispatch.gone:
                self._looked_up = -float("inf")   # a worker went away: look them up again next time
        return RolloutReply(xyz=np.concatenate([r.xyz for r in replies]),
                            painted=np.concatenate([r.painted for r in replies]),
                            order=[o for r in replies for o in r.order], feature=replies[0].feature,
                            workers=[w for r in replies for w in r.workers])


class _Dispatch:
    """One batch's chunks handed to workers one at a time, each worker on its own thread (the
    caller's thread serves the first), until every chunk is answered or no worker is left."""

    def __init__(self, node: Node, parts: list[RolloutRequest], timeout: float) -> None:
        self.node, self.parts, self.timeout = node, parts, timeout
        self.todo = list(range(len(parts)))[::-1]     # popped from the end: chunk 0 first
        self.done: dict[int, RolloutReply] = {}
        self.in_flight = 0
        self.error: RpcError | None = None
        self.gone: list[NoAnswer] = []
        self.changed = threading.Condition()

    def run(self, workers: list[str]) -> list[RolloutReply]:
        threads = [threading.Thread(target=self.serve, args=(w,), name=f"rollout:{w}", daemon=True)
                   for w in workers[1:]]
        for t in threads:
            t.start()
        self.serve(workers[0])
        for t in threads:
            t.join()
        if self.error is not None:
            raise self.error
        if len(self.done) < len(self.parts):
            raise self.gone[-1]
        return [self.done[i] for i in range(len(self.parts))]

    def serve(self, worker: str) -> None:
        while True:
            with self.changed:              # wait while others may still hand a chunk back
                self.changed.wait_for(lambda: self.todo or not self.in_flight or self.error)
                if self.error is not None or not self.todo:
                    return
                i = self.todo.pop()
                self.in_flight += 1
            try:
                reply = self.node.request(worker, self.parts[i], RolloutReply, timeout=self.timeout)
                reply.workers = [worker]
            except RpcError as exc:
                with self.changed:
                    self.in_flight -= 1
                    if isinstance(exc, NoAnswer):
                        self.todo.append(i)     # another worker takes it; this one is gone
                        self.gone.append(exc)
                    else:
                        self.error = exc
                    self.changed.notify_all()
                return
            with self.changed:
                self.in_flight -= 1
                self.done[i] = reply
                self.changed.notify_all()


def spread_rollouts(node: Node, request: RolloutRequest, prefix: str = "teoSim",
                    timeout: float = 30.0) -> RolloutReply:
    """One batch over the live workers; a caller with many batches keeps a RolloutPool."""
    return RolloutPool(node, prefix, timeout).run(request)
