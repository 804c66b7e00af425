"""Rollouts: the request and reply the planner sends to simulator workers, and the pool that
spreads a batch over every live worker (`<prefix>/rollout/<worker>`). The computation itself is in
`shared.sim.rollout`; this contract needs no dartpy.
"""
from __future__ import annotations

import threading
import time
from typing import Annotated, ClassVar

import msgspec
import numpy as np

from shared.bus import NoAnswer, Node, RpcError, message
from shared.bus.codec import unit
from shared.contracts import keys

ROLLOUT_TIMEOUT = 30.0
"""Seconds a batch's chunk may take from request to reply: the pool's wait, and the deadline past
which a worker no longer starts a chunk that waited in its queue (its pool has given up)."""


@message("cgda.RolloutRequest", 1)
class RolloutRequest(msgspec.Struct, kw_only=True):
    """A batch of trajectories of one part: `points[b, t, j]` for joints `joints`."""
    part: str
    joints: list[int]
    points: Annotated[np.ndarray, unit("deg", "(B, T, J)")]
    feature: str = ""                       # "tool", an object name, "" = what the part holds or its tool
    start: Annotated[np.ndarray | None, unit("deg", "(dof,); nil: the live pose at the request")] = None
    substeps: int = 10
    max_bytes: ClassVar[int] = 8 * 1024 * 1024
    """An optimizer's batch is about 200 kB (e.g. 200 trajectories × 16 points × 6 joints × 8 B);
    40 times that leaves room for larger populations and refuses nonsense before it is decoded."""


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
    return sorted(_worker_modules(node, prefix))


def _worker_modules(node: Node, prefix: str) -> dict[str, str]:
    """Each live worker's key → the module serving it, whose `@alive` token the pool watches."""
    base = keys.rollout(prefix) + "/"
    return {k: info["name"] for info in node.live_modules().values()
            for k in info.get("keys", {}).get("rpc", []) if k.startswith(base)}


class RolloutPool:
    """Spreads rollout batches over every live simulator worker, balancing the load.

    A batch is cut into chunks of at least `MIN_CHUNK` trajectories, up to `CHUNKS_PER_WORKER`
    per worker, and each worker takes the next chunk as soon as it has answered the last, so a
    slower worker (another host, a busier core) does less of the batch instead of holding it up.
    A chunk whose worker stops answering goes to another worker; a refused chunk (out of limits,
    wrong shape) fails the batch with the worker's message.

    The pool watches the workers' liveliness tokens: when one vanishes (killed, crashed, its host
    lost) its chunk goes to the others at once, logged, instead of after the reply timeout.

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

    def __init__(self, node: Node, prefix: str = "teoSim", timeout: float = ROLLOUT_TIMEOUT,
                 refresh: float = 2.0) -> None:
        self.node, self.prefix, self.timeout, self.refresh = node, prefix, timeout, refresh
        self._workers: dict[str, str] = {}                # key → module name
        self._looked_up = -float("inf")
        self._lock = threading.Lock()
        self._dispatch: _Dispatch | None = None
        node.watch_presence().on_leave(self._left)

    def workers(self) -> list[str]:
        if time.monotonic() - self._looked_up > self.refresh or not self._workers:
            found = _worker_modules(self.node, self.prefix)
            with self._lock:
                self._workers, self._looked_up = found, time.monotonic()
        return sorted(self._workers)

    def _left(self, name: str) -> None:
        """A module's token vanished: if it was a worker, forget it, and take back its chunk."""
        with self._lock:
            keys_gone = [k for k, n in self._workers.items() if n == name]
            for k in keys_gone:
                del self._workers[k]
            dispatch = self._dispatch
        if keys_gone:
            self.node.log.info("rollout worker %s vanished (its @alive token is gone): %d worker(s) left",
                               name, len(self._workers))
        if keys_gone and dispatch is not None:
            dispatch.vanished(name, keys_gone)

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
        with self._lock:
            dispatch = self._dispatch = _Dispatch(self.node, parts, self.timeout, dict(self._workers))
        try:
            replies = dispatch.run(workers[:len(parts)])
        finally:
            with self._lock:
                self._dispatch = None
                if dispatch.gone:
                    self._looked_up = -float("inf")   # a worker went away: look them up again next time
        return RolloutReply(xyz=np.concatenate([r.xyz for r in replies]),
                            painted=np.concatenate([r.painted for r in replies]),
                            order=[o for r in replies for o in r.order], feature=replies[0].feature,
                            workers=[w for r in replies for w in r.workers])


class _Dispatch:
    """One batch's chunks handed to workers one at a time, each worker on its own thread, until
    every chunk is answered or no worker is left.

    A worker that does not answer, or whose token vanishes, hands its chunk back to the others;
    the batch then no longer waits for that worker's thread, which ends when its request does.
    """

    def __init__(self, node: Node, parts: list[RolloutRequest], timeout: float, names: dict[str, str]) -> None:
        self.node, self.parts, self.timeout, self.names = node, parts, timeout, names
        self.todo = list(range(len(parts)))[::-1]     # popped from the end: chunk 0 first
        self.done: dict[int, RolloutReply] = {}
        self.assigned: dict[str, int] = {}           # worker key → the chunk it is working on
        self.serving: set[str] = set()               # workers still taking chunks
        self.error: RpcError | None = None
        self.gone: list[NoAnswer] = []
        self.changed = threading.Condition()

    def run(self, workers: list[str]) -> list[RolloutReply]:
        self.serving = set(workers)
        for w in workers:
            threading.Thread(target=self.serve, args=(w,), name=f"rollout:{w}", daemon=True).start()
        with self.changed:
            self.changed.wait_for(lambda: self.error is not None or len(self.done) == len(self.parts)
                                  or not self.serving)
            if self.error is not None:
                raise self.error
            if len(self.done) < len(self.parts):
                raise self.gone[-1]
            return [self.done[i] for i in range(len(self.parts))]

    def vanished(self, name: str, workers: list[str]) -> None:
        """Called when module `name` (serving `workers`) left: its chunk goes back to the others."""
        with self.changed:
            for w in workers:
                if w not in self.serving:
                    continue
                self.serving.discard(w)
                self.gone.append(NoAnswer(f"rollout worker {name} ({w}) vanished"))
                if (i := self.assigned.pop(w, None)) is not None and i not in self.done:
                    self.todo.append(i)
                    self._redispatched(w, i, "vanished (its @alive token is gone)")
            self.changed.notify_all()

    def _redispatched(self, worker: str, i: int, why: str) -> None:
        self.node.log.warning("rollout worker %s (%s) %s: chunk %d of %d (%d trajectories) re-dispatched to "
                              "%d other worker(s)", self.names.get(worker, "?"), worker, why, i, len(self.parts),
                              len(self.parts[i].points), len(self.serving - {worker}))

    def serve(self, worker: str) -> None:
        while True:
            with self.changed:              # wait while others may still hand a chunk back
                self.changed.wait_for(lambda: self.todo or not self.assigned or self.error is not None
                                      or worker not in self.serving)
                if self.error is not None or not self.todo or worker not in self.serving:
                    self.serving.discard(worker)
                    self.changed.notify_all()
                    return
                i = self.todo.pop()
                self.assigned[worker] = i
            try:
                reply = self.node.request(worker, self.parts[i], RolloutReply, timeout=self.timeout)
                reply.workers = [worker]
            except Exception as exc:                      # whatever it is, the batch must hear of it, never hang
                if not isinstance(exc, RpcError):
                    exc = RpcError(f"rollout request to {worker} failed: {type(exc).__name__}: {exc}")
                with self.changed:
                    if self.assigned.get(worker) == i:    # else it was taken back when the worker vanished
                        del self.assigned[worker]
                        if isinstance(exc, NoAnswer):
                            self.todo.append(i)           # another worker takes it; this one is gone
                            self.gone.append(exc)
                            self._redispatched(worker, i, "did not answer")
                        else:
                            self.error = exc
                    self.serving.discard(worker)
                    self.changed.notify_all()
                return
            with self.changed:
                if self.assigned.get(worker) == i:
                    del self.assigned[worker]
                if i in self.todo:                        # a late answer from a worker given up for gone
                    self.todo.remove(i)
                self.done.setdefault(i, reply)
                self.changed.notify_all()


def spread_rollouts(node: Node, request: RolloutRequest, prefix: str = "teoSim",
                    timeout: float = ROLLOUT_TIMEOUT) -> RolloutReply:
    """One batch over the live workers; a caller with many batches keeps a RolloutPool."""
    return RolloutPool(node, prefix, timeout).run(request)
