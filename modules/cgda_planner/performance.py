"""Performing the winner: the joint trajectory sent once, as one timed trajectory, to the controller
manager, which runs it in its own loop on the dynamic simulation; the features measured while the
arm holds each point.

The scene is reset first (arm at its zero pose, a clean wall) and every joint of the arm put in
`posd` through the control board's RPC. Then the whole winner goes to `<prefix>/<arm>/trajectory`
as one JointTrajectory: from where the arm is to the start pose, then to each point in
`duration()` (linear in joint space, as the rollouts assume), holding each point for `hold` s.
No command stream leaves this module, so a busy machine cannot stall the arm mid-move; this module
checks the limits before anything is sent, and the board checks them again (and the speeds).

Each point is measured in its hold, from `settle` s after the arm arrived (the servo's lag decays)
to the hold's end: the arm's joints from the part's state, the features from the simulator's scene
state (asked with `SimClient.scene()` as each window opens, and as `<prefix>/scene/state`
publishes it) and, when a camera tracker publishes `tracker/<object>/features` (any object: the
marker's X Y Z, a surface's % painted), from the camera too. Each is the latest sample *stamped*
inside the window, picked after the fact, so a measurement is never one of the moving arm however
late this process or the simulator gets to it (on a loaded machine a scene query was answered
after the hold had ended, and the published scene skipped a whole window); a feature the camera
did not see in the window is NaN, not an older value. The windows come from the progress the
board publishes on the part's state (its trajectory time), so a slow or stalled simulator, for
which the board stops the trajectory's clock, does not shift them.
"""
from __future__ import annotations

import threading
import time
import uuid
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from shared.bus import Node, RpcError
from shared.contracts import keys
from shared.contracts.board import BoardClient, JointState, JointTrajectory, Mode, TrajectoryResult
from shared.contracts.sim import SceneState, SimClient
from shared.contracts.tracker import Features

from .features import FeatureMap, canonical


class PerformanceError(RuntimeError):
    """The winner could not be performed (no controller, a refused or stopped trajectory, nothing measured)."""


@dataclass(frozen=True)
class Performance:
    measured: np.ndarray            # [P, F] from the simulator's scene in each point's hold
    camera: np.ndarray | None       # [P, F] from the camera tracker (NaN: not seen), None: no tracker
    joints: np.ndarray              # [P, dof] measured joint positions in each point's hold (deg)
    order: list[int]                # squares painted, in order, during the whole performance


@dataclass
class Performer:
    node: Node
    part: str
    joints: list[int]
    lower: np.ndarray               # [dof] joint limits of the part (deg)
    upper: np.ndarray
    max_velocity: np.ndarray        # [dof] deg/s
    features: FeatureMap
    prefix: str = "teoSim"
    held: str = "marker"            # the object whose position X Y Z are
    segment: float = 1.0            # s per point at least
    speed: float = 0.8              # fraction of the max joint velocity a segment may use
    hold: float = 0.8               # s the arm holds each point: settle, then the measuring window
    settle: float = 0.2             # s of each hold before measuring (the sim servo lags by ~v/20 s·deg/s)
    settle_timeout: float = 5.0     # s to see the reset in the arm's state, and the last states after the end

    def check(self, start: np.ndarray, trajectory: np.ndarray) -> None:
        full = np.vstack([start, self.expand(start, trajectory)])
        bad = np.argwhere((full < self.lower) | (full > self.upper) | ~np.isfinite(full))
        if bad.size:
            p, j = bad[0]
            raise PerformanceError(f"{self.part}: joint {j} at point {p} would be {full[p, j]:g} deg, outside "
                                   f"[{self.lower[j]:g}, {self.upper[j]:g}]; nothing was sent")
        if not 0 < self.settle < self.hold:
            raise PerformanceError(f"settle ({self.settle:g} s) must be within the hold ({self.hold:g} s)")

    def expand(self, start: np.ndarray, trajectory: np.ndarray) -> np.ndarray:
        """[P, dof]: the evolved joints from `trajectory`, the others held at `start`."""
        full = np.tile(start, (len(trajectory), 1))
        full[:, self.joints] = trajectory
        return full

    def duration(self, a: np.ndarray, b: np.ndarray) -> float:
        """Seconds for the move a → b: `segment`, or longer so that no joint exceeds `speed`·max
        velocity. Every joint then moves in step, so the arm follows the straight line in joint
        space that the rollouts assumed (a rate-limited joint lagging behind would bend it)."""
        return max(self.segment, float(np.max(np.abs(b - a) / (self.speed * self.max_velocity))))

    def schedule(self, here: np.ndarray, start: np.ndarray, poses: np.ndarray) -> tuple[JointTrajectory, np.ndarray]:
        """The whole performance as one trajectory from `here`, and when (s from its start) the arm
        arrives at each pose: to `start` as fast as `speed` allows (at least `settle`), then each pose
        in `duration()` and held for `hold` (a second point at the same place)."""
        t = max(self.settle, float(np.max(np.abs(start - here) / (self.speed * self.max_velocity))))
        times, positions, arrivals, previous = [t], [start], [], start
        for pose in poses:
            t += self.duration(previous, pose)
            arrivals.append(t)
            t += self.hold
            times += [arrivals[-1], t]
            positions += [pose, pose]
            previous = pose
        return (JointTrajectory(times=np.array(times), positions=np.array(positions),
                                id=f"{self.node.name}-{uuid.uuid4().hex[:8]}"), np.array(arrivals))

    def perform(self, start: np.ndarray, trajectory: np.ndarray, cancel: threading.Event) -> Performance:
        self.check(start, trajectory)
        sim = SimClient(self.node, keys.sim_rpc(self.prefix))
        board = BoardClient(self.node, self.prefix, self.part)
        states = Stamped(self.node, keys.part_state(self.prefix, self.part), JointState)
        scenes = Stamped(self.node, keys.scene_state(self.prefix), SceneState)
        camera = CameraFeatures(self.node.subscriber(keys.tracker_features("*"), Features, depth=256,
                                                     latched=False), self.features.keys)
        poses = self.expand(start, trajectory)
        pool = ThreadPoolExecutor(1, thread_name_prefix=f"perform:{self.part}")
        running: Future[TrajectoryResult] | None = None
        finished = False                 # the board answered the trajectory completed or stopped
        try:
            sim.reset()
            here = self._fresh(states, time.time())
            for j in range(len(start)):          # after the reset is seen: posd holds the reset pose
                board.set_mode(j, Mode.POSD)
            request, arrivals = self.schedule(here, start, poses)
            running = pool.submit(board.execute, request)
            opens, asked = arrivals + self.settle, 0
            while not running.done():
                if cancel.is_set():
                    raise PerformanceError("cancelled")
                camera.drain(0.02)
                progress = states.seen[-1][1].trajectory if states.seen else None
                if progress is not None and progress.id == request.id:
                    due = int(np.searchsorted(opens, progress.elapsed, side="right"))
                    if due > asked:           # a hold's window opened: the scene now, beside the published ones
                        scenes.keep(sim.scene())
                        asked = due
            result = running.result()
            finished = True
            if not result.completed:
                raise PerformanceError(f"{self.prefix}/{self.part}: the trajectory was {result.status.value} at "
                                       f"point {result.point}: {result.reason}")
            ended = time.time()           # what was stamped before the answer may still be on its way
            states.wait_past(ended, self.settle_timeout)
            scenes.wait_past(ended, self.settle_timeout)
            measured, reached, seen = [], [], []
            for k, arrived in enumerate(arrivals):
                window, arm = self._hold(states, request.id, arrived, k)
                reached.append(np.asarray(arm.position, float))
                scene = scenes.last(window, f"point {k}")
                xyz = 1000.0 * (scene.position(self.held) if self.held in scene.objects else np.full(3, np.nan))
                measured.append(self.features.row(xyz, scene.percent, scene.order))
                seen.append(camera.between(*window))
            return Performance(np.array(measured), None if camera.absent else np.array(seen),
                               np.array(reached), list(scene.order))
        except RpcError as exc:
            raise PerformanceError(f"performing on {self.prefix}/{self.part}: {exc}") from None
        finally:
            if running is not None and not finished:
                # cancelled, failed, or the wait for the answer timed out while the board runs on:
                # the arm stops where it is
                board.call("set", "stos")
            pool.shutdown(wait=True)
            states.close()
            scenes.close()

    def _hold(self, states: Stamped[JointState], id: str, arrived: float, k: int) -> tuple[tuple[float, float],
                                                                                          JointState]:
        """Point `k`'s measuring window in wall-clock time and the arm's last state in it: the states
        whose trajectory progress is `settle` to `hold` s past the arrival (the board's trajectory
        time, which stands still while the arm cannot follow, e.g. a stalled simulator)."""
        inside = [m for _, m in states.seen if m.trajectory is not None and m.trajectory.id == id
                  and arrived + self.settle <= m.trajectory.elapsed <= arrived + self.hold]
        if not inside:
            raise PerformanceError(f"no state of {self.prefix}/{self.part} during the hold of point {k}")
        return (inside[0].stamp, inside[-1].stamp), inside[-1]

    def _fresh(self, states: Stamped[JointState], since: float) -> np.ndarray:
        """The arm's joints from a state stamped after `since` (wall clock): the reset pose, not an older one."""
        states.wait_past(since, self.settle_timeout)
        if states.seen and states.seen[-1][0] >= since:
            return np.asarray(states.seen[-1][1].position, float)
        raise PerformanceError(f"no state of {self.prefix}/{self.part} after the reset within "
                               f"{self.settle_timeout:g} s")


M = TypeVar("M", JointState, SceneState)


class Stamped(Generic[M]):
    """Every message on a key with its `stamp`, kept for the length of a performance, so a window
    of time is read after the fact."""

    def __init__(self, node: Node, key: str, cls: type[M]) -> None:
        self.key, self.keeping = key, True
        self.seen: list[tuple[float, M]] = []
        node.subscriber(key, cls, on_message=self.keep)

    def keep(self, msg: M) -> None:
        if self.keeping:
            self.seen.append((msg.stamp, msg))

    def wait_past(self, t: float, timeout: float) -> None:
        """Waits up to `timeout` s for a message stamped at or after `t` (wall clock)."""
        deadline = time.monotonic() + timeout
        while not (self.seen and self.seen[-1][0] >= t) and time.monotonic() < deadline:
            time.sleep(0.01)

    def last(self, window: tuple[float, float], what: str) -> M:
        """The latest message stamped inside `window`; raises PerformanceError naming `what` if none is."""
        inside = [m for stamp, m in self.seen if window[0] <= stamp <= window[1]]
        if not inside:
            raise PerformanceError(f"no message on {self.key} stamped in the hold of {what} "
                                   f"({window[1] - window[0]:.2f} s)")
        return inside[-1]

    def close(self) -> None:
        """Stops keeping messages (the bus has no undeclare for one subscriber: it stays, idle)."""
        self.keeping = False


class CameraFeatures:
    """The action's features as camera trackers publish them (older recordings' `x y z` taken as `X Y Z`), per frame.

    Every valid feature is kept with its frame's stamp (a performance is short), so a window is
    read after the fact: `between(t0, t1)` waits up to `wait` s until every tracked object has
    been published from a frame stamped at or after `t1`, and returns the features from the frames
    stamped inside [t0, t1] (image stamps and times are both wall-clock seconds). No tracker at
    all is found out once, on the first call.
    """

    def __init__(self, subscriber, keys: tuple[str, ...], wait: float = 1.0) -> None:
        self.subscriber, self.keys, self.wait = subscriber, keys, wait
        self.objects: dict[str, float] = {}                       # object → stamp of its latest message
        self.values: dict[str, list[tuple[float, float]]] = {}    # feature → [(stamp, value)] as seen
        self.absent = False

    def drain(self, timeout: float) -> None:
        """Takes what the trackers published, waiting up to `timeout` s for the first of it."""
        item = self.subscriber.next(timeout=timeout)
        while item is not None:
            m = item.msg
            self.objects[m.object] = max(m.stamp, self.objects.get(m.object, m.stamp))
            if m.valid:
                for name, value in zip(m.names, np.asarray(m.values, float).tolist()):
                    self.values.setdefault(canonical(name), []).append((m.stamp, value))
            item = self.subscriber.next(timeout=0)

    def between(self, t0: float, t1: float) -> np.ndarray:
        """[F]: each feature from the latest frame stamped in [t0, t1], NaN where none saw it."""
        if self.absent:
            return np.full(len(self.keys), np.nan)
        deadline = time.monotonic() + self.wait
        while time.monotonic() < deadline:
            self.drain(timeout=0.02)
            if self.objects and min(self.objects.values()) >= t1:
                break
        self.absent = not self.objects
        inside = {k: [(stamp, v) for stamp, v in seen if t0 <= stamp <= t1] for k, seen in self.values.items()}
        return np.array([max(inside[k])[1] if inside.get(k) else np.nan for k in self.keys], float)
