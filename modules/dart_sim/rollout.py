"""Kinematic rollouts for the planner: joint trajectories → feature trajectories (EC fitness).

A rollout runs on a snapshot of the live world (joint positions, what each hand holds, object
positions, the wall's geometry) and never touches the live simulation. Each trajectory starts
from the snapshot pose with a clean wall; between consecutive points the arm moves by linear
joint interpolation (`substeps` samples per segment), and the wall is painted along the way.
Tool points come from the numpy DH chain (`shared.robot.fk_batch`, vectorized over the whole
batch) when it matches the DART skeleton, else from a clone of the DART skeleton; the wall is
painted for the whole batch at once (`PaintWall.paint_batch`, the live world's rule).
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import dartpy as dart
import msgspec
import numpy as np

from shared.bus import NoAnswer, Node, RpcError, message
from shared.robot import fk_batch
from shared.robot.model import Robot

from .scene import PaintWall, WallSpec

MAX_SAMPLES = 5_000_000          # B·T·substeps per request: bounds one request's memory and time


@message("cgda.RolloutRequest", 1)
class RolloutRequest(msgspec.Struct, kw_only=True):
    """A batch of trajectories of one part: `points[b, t, j]` in degrees for joints `joints`."""
    part: str
    joints: list[int]
    points: np.ndarray                      # (B, T, J) deg
    feature: str = ""                       # "tool", an object name, "" = what the part holds or its tool
    start: np.ndarray | None = None         # (dof,) deg; default: the live pose at the request
    substeps: int = 10


@message("cgda.RolloutReply", 1)
class RolloutReply(msgspec.Struct, kw_only=True):
    xyz: np.ndarray                         # (B, T, 3) feature position in mm, root frame
    painted: np.ndarray                     # (B, T) % of the wall painted after each point
    order: list[list[int]]                  # per trajectory, squares in the order painted
    feature: str
    workers: list[str] = msgspec.field(default_factory=list)


@dataclass(frozen=True)
class Snapshot:
    """What a rollout needs of the live world, copied under the world's lock."""
    robot: Robot
    positions: dict[str, np.ndarray]        # part → deg
    held: dict[str, str]                    # object → part
    objects: dict[str, np.ndarray]          # object → position (m), for objects nobody holds
    wall: WallSpec | None
    grips: dict[str, tuple[float, float, float]]   # object → offset from the tool point, tool frame


class DartKinematics:
    """Tool points from a private clone of the DART skeleton (a Python loop over configurations)."""

    def __init__(self, skeleton: dart.dynamics.Skeleton, robot: Robot) -> None:
        self.skel = skeleton.clone()
        self._lock = threading.Lock()
        self._parts = {n: (np.array([self.skel.getJoint(j.name).getIndexInSkeleton(0)
                                     for j in p.joints]), self.skel.getBodyNode(p.tool_link))
                       for n, p in robot.parts.items()}

    def tool_points(self, part: str, q_deg: np.ndarray, offsets=((0.0, 0.0, 0.0),)) -> np.ndarray:
        """(N, M, 3) root-frame positions of M `offsets` (tool frame) at N configurations (deg)."""
        dofs, tool = self._parts[part]
        poses = []
        with self._lock:
            for q in np.radians(q_deg):
                self.skel.setPositions(dofs, q)
                poses.append(tool.getWorldTransform().matrix())
        return _offset_points(np.array(poses), offsets)


class DHKinematics:
    """Tool points from the robot file's DH chain, vectorized over the batch."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    def tool_points(self, part: str, q_deg: np.ndarray, offsets=((0.0, 0.0, 0.0),)) -> np.ndarray:
        """(N, M, 3) root-frame positions of M `offsets` (tool frame) at N configurations (deg)."""
        return _offset_points(fk_batch(self.robot.part(part), q_deg), offsets)


def _offset_points(poses: np.ndarray, offsets) -> np.ndarray:
    """(N, M, 3): M tool-frame offsets seen from the root at N tool poses (N, 4, 4)."""
    offsets = np.asarray(offsets, float).reshape(-1, 3)
    return poses[:, None, :3, 3] + np.einsum("nij,mj->nmi", poses[:, :3, :3], offsets)


def choose_kinematics(skeleton: dart.dynamics.Skeleton, robot: Robot, samples: int = 50,
                      tolerance: float = 1e-6) -> DHKinematics | DartKinematics:
    """The DH chain when it gives DART's tool points (within `tolerance` m) everywhere it was tried."""
    dart_kin, dh = DartKinematics(skeleton, robot), DHKinematics(robot)
    rng = np.random.default_rng(0)
    for name, part in robot.parts.items():
        q = rng.uniform(part.lower, part.upper, (samples, part.dof))
        if np.abs(dart_kin.tool_points(name, q) - dh.tool_points(name, q)).max() > tolerance:
            return dart_kin
    return dh


class Rollout:
    """Runs rollout requests against a snapshot; pure computation, no bus."""

    def __init__(self, kinematics: DHKinematics | DartKinematics) -> None:
        self.kin = kinematics

    def run(self, req: RolloutRequest, snap: Snapshot) -> RolloutReply:
        part = self._check(req, snap)
        start = snap.positions[req.part] if req.start is None else np.asarray(req.start, float)
        B, T, _ = req.points.shape
        full = np.broadcast_to(start, (B, T, part.dof)).copy()
        full[:, :, req.joints] = req.points
        seq = np.concatenate([np.broadcast_to(start, (B, 1, part.dof)), full], axis=1)
        frac = np.arange(1, req.substeps + 1) / req.substeps                       # (S,)
        path = seq[:, :-1, None] + (seq[:, 1:, None] - seq[:, :-1, None]) * frac[:, None]
        # the part paints with what it holds, else with its tool point; one FK pass gives both the
        # brush (offset 0) and, when it differs, the feature (offset 1), at the start pose too
        held = next((o for o, p in snap.held.items() if p == req.part), None)
        feature = req.feature or held or "tool"
        brush_offset = snap.grips[held] if held else (0.0, 0.0, 0.0)
        offsets = [brush_offset, (0.0, 0.0, 0.0)] if feature == "tool" and held else [brush_offset]
        q = np.concatenate([start[None], path.reshape(-1, part.dof)])
        points = self.kin.tool_points(req.part, q, offsets)                       # (1 + B·T·S, M, 3)
        brush = points[1:, 0].reshape(B, T, req.substeps, 3)
        if feature in ("tool", held):
            xyz = points[1:, -1].reshape(B, T, req.substeps, 3)[:, :, -1]
        else:
            xyz = np.broadcast_to(self._fixed_point(feature, snap), (B, T, 3))
        painted, order = np.zeros((B, T)), [[] for _ in range(B)]
        if snap.wall is not None:
            moving = np.concatenate([np.broadcast_to(points[0, 0], (B, 1, 3)), brush.reshape(B, -1, 3)], axis=1)
            still = self._other_painters(req.part, snap)
            percent, order = PaintWall(snap.wall).paint_batch(moving[:, :, None], still)
            painted = percent[:, 1:].reshape(B, T, req.substeps)[:, :, -1]
        return RolloutReply(xyz=np.ascontiguousarray(xyz) * 1000.0, painted=painted, order=order,
                            feature=feature)

    @staticmethod
    def _check(req: RolloutRequest, snap: Snapshot):
        try:
            part = snap.robot.part(req.part)
        except KeyError as exc:
            raise ValueError(f"rollout: {exc.args[0]}") from None
        pts = np.asarray(req.points)
        if pts.ndim != 3 or pts.shape[2] != len(req.joints) or pts.shape[0] * pts.shape[1] == 0:
            raise ValueError(f"rollout: points must have shape (B, T, {len(req.joints)}) for joints "
                             f"{req.joints}, got {pts.shape}")
        if len(set(req.joints)) != len(req.joints) or any(not 0 <= j < part.dof for j in req.joints):
            raise ValueError(f"rollout: joints {req.joints} must be distinct indices in 0..{part.dof - 1}")
        if not 1 <= req.substeps <= 1000 or pts.shape[0] * pts.shape[1] * req.substeps > MAX_SAMPLES:
            raise ValueError(f"rollout: substeps {req.substeps} must be 1..1000 and B·T·substeps "
                             f"≤ {MAX_SAMPLES}")
        if not np.isfinite(pts).all():
            raise ValueError("rollout: points contain NaN or inf")
        lo, hi = part.lower[req.joints], part.upper[req.joints]
        bad = np.argwhere((pts < lo) | (pts > hi))
        if bad.size:
            b, t, j = bad[0]
            raise ValueError(f"rollout: points[{b}, {t}, {j}] = {pts[b, t, j]:g} deg is outside "
                             f"{part.joints[req.joints[j]].name} [{lo[j]:g}, {hi[j]:g}]")
        if req.start is not None:
            s = np.asarray(req.start, float)
            if s.shape != (part.dof,) or not np.isfinite(s).all() or ((s < part.lower) | (s > part.upper)).any():
                raise ValueError(f"rollout: start must be {part.dof} finite in-limit degrees, got {s.tolist()}")
        if req.feature not in ("", "tool") and req.feature not in snap.objects and req.feature not in snap.held:
            raise ValueError(f"rollout: unknown feature {req.feature!r}; use 'tool' or one of "
                             f"{sorted({*snap.objects, *snap.held})}")
        return part

    def _fixed_point(self, obj: str, snap: Snapshot) -> np.ndarray:
        if obj in snap.held:                                       # held by another, still part
            holder = snap.held[obj]
            return self.kin.tool_points(holder, snap.positions[holder][None], [snap.grips[obj]])[0, 0]
        return snap.objects[obj]

    def _other_painters(self, part: str, snap: Snapshot) -> np.ndarray:
        """(K, 3): the still parts' brushes (held object, else tool point)."""
        holding = {p: o for o, p in snap.held.items()}
        return np.array([self.kin.tool_points(n, snap.positions[n][None],
                                              [snap.grips[holding[n]] if n in holding else (0, 0, 0)])[0, 0]
                         for n in snap.robot.parts if n != part]).reshape(-1, 3)


def rollout_workers(node: Node, prefix: str = "teoSim") -> list[str]:
    """Keys `<prefix>/rollout/<name>` of every live simulator serving rollouts."""
    base = f"{prefix}/rollout/"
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
