"""Performing the winner: the joint trajectory streamed through the controller manager to the
dynamic simulation, and the features measured while the arm moves.

The scene is reset first (arm at its zero pose, a clean wall), every joint of the arm is put in
`posd` (position direct) through the control board's RPC, and the pose is streamed on
`<prefix>/<arm>/command` at `rate` Hz, moving linearly in joint space from point to point as the
rollouts assume, never faster than 80 % of the joints' max velocity. The control board refuses
anything outside the joint limits and rate-limits to the max velocity; this module checks the
limits before a single command goes out.

After each point the arm is given time to settle and the features are read: from the
simulator's scene (the object's position, painted squares) and, when a camera tracker publishes
`tracker/<object>/features` (any object: the marker's X Y Z, a surface's % painted), from the
camera too — from frames taken after the arm settled, so a measurement is never one of the
moving arm; a feature the camera did not see in them is NaN, not an older value.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from shared.bus import Node, RpcError
from shared.contracts import keys
from shared.contracts.board import BoardClient, JointCommand, Mode
from shared.contracts.sim import SimClient
from shared.contracts.tracker import Features

from .features import FeatureMap, canonical


class PerformanceError(RuntimeError):
    """The winner could not be performed (no controller, refused command, arm never settled)."""


@dataclass(frozen=True)
class Performance:
    measured: np.ndarray            # [P, F] from the simulator's scene after each point
    camera: np.ndarray | None       # [P, F] from the camera tracker (NaN: not seen), None: no tracker
    joints: np.ndarray              # [P, dof] measured joint positions after each point (deg)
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
    rate: float = 50.0              # Hz of the command stream
    settle_tolerance: float = 0.2   # deg
    settle_timeout: float = 5.0     # s

    def check(self, start: np.ndarray, trajectory: np.ndarray) -> None:
        full = np.vstack([start, self.expand(start, trajectory)])
        bad = np.argwhere((full < self.lower) | (full > self.upper) | ~np.isfinite(full))
        if bad.size:
            p, j = bad[0]
            raise PerformanceError(f"{self.part}: joint {j} at point {p} would be {full[p, j]:g} deg, outside "
                                   f"[{self.lower[j]:g}, {self.upper[j]:g}]; nothing was sent")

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

    def perform(self, start: np.ndarray, trajectory: np.ndarray, cancel: threading.Event) -> Performance:
        self.check(start, trajectory)
        sim = SimClient(self.node, keys.sim_rpc(self.prefix))
        board = BoardClient(self.node, self.prefix, self.part)
        state, command = board.state(), board.commands()
        camera = CameraFeatures(self.node.subscriber(keys.tracker_features("*"), Features, depth=256,
                                                     latched=False), self.features.keys)
        try:
            sim.reset()
            for j in range(len(start)):
                board.set_mode(j, Mode.POSD)
            self._settle(state, command, start, cancel)
            poses = self.expand(start, trajectory)
            measured, seen, reached = [], [], []
            previous = start
            for target in poses:
                steps = max(1, int(round(self.duration(previous, target) * self.rate)))
                for s in range(1, steps + 1):
                    if cancel.is_set():
                        raise PerformanceError("cancelled")
                    command.put(JointCommand(mode=Mode.POSD, values=previous + (target - previous) * s / steps))
                    time.sleep(1.0 / self.rate)
                reached.append(self._settle(state, command, target, cancel))
                settled = time.time()
                scene = sim.scene()
                xyz = 1000.0 * (scene.position(self.held) if self.held in scene.objects else np.full(3, np.nan))
                measured.append(self.features.row(xyz, scene.percent, scene.order))
                seen.append(camera.since(settled))
                previous = target
            return Performance(np.array(measured), None if camera.absent else np.array(seen),
                               np.array(reached), list(scene.order))
        except RpcError as exc:
            raise PerformanceError(f"performing on {self.prefix}/{self.part}: {exc}") from None

    def _settle(self, state, command, target: np.ndarray, cancel: threading.Event) -> np.ndarray:
        """Keeps streaming `target` until the arm is within tolerance of it; returns the reached pose."""
        deadline = time.monotonic() + self.settle_timeout
        while not cancel.is_set():
            command.put(JointCommand(mode=Mode.POSD, values=np.asarray(target, float)))
            state.next(timeout=1.0 / self.rate)          # wait for a fresh state sample
            now = state.latest()
            if now is not None and np.abs(now.position - target).max() <= self.settle_tolerance:
                return np.asarray(now.position, float)
            if time.monotonic() > deadline:
                pos = None if now is None else np.round(now.position, 1).tolist()
                raise PerformanceError(f"{self.prefix}/{self.part} did not reach {np.round(target, 1).tolist()} "
                                       f"within {self.settle_timeout:g} s (at {pos})")
        raise PerformanceError("cancelled")


class CameraFeatures:
    """The action's features as camera trackers publish them (older recordings' `x y z` taken as `X Y Z`), per frame.

    `since(t)` waits up to `wait` s until every tracked object has been published from a frame
    stamped at or after `t` (image stamps and `t` are both wall-clock seconds), and returns the
    action's features from those frames. No tracker at all is found out once, on the first call.
    """

    def __init__(self, subscriber, keys: tuple[str, ...], wait: float = 1.0) -> None:
        self.subscriber, self.keys, self.wait = subscriber, keys, wait
        self.objects: dict[str, float] = {}                  # object → stamp of its latest message
        self.values: dict[str, tuple[float, float]] = {}     # feature → (value, stamp), when seen
        self.absent = False

    def _drain(self, timeout: float) -> None:
        item = self.subscriber.next(timeout=timeout)
        while item is not None:
            m = item.msg
            self.objects[m.object] = max(m.stamp, self.objects.get(m.object, m.stamp))
            if m.valid:
                for name, value in zip(m.names, np.asarray(m.values, float).tolist()):
                    self.values[canonical(name)] = (value, m.stamp)
            item = self.subscriber.next(timeout=0)

    def since(self, t: float) -> np.ndarray:
        """[F]: each feature from a frame at or after `t`, NaN where no such frame saw it."""
        if self.absent:
            return np.full(len(self.keys), np.nan)
        deadline = time.monotonic() + self.wait
        while time.monotonic() < deadline:
            self._drain(timeout=0.02)
            if self.objects and min(self.objects.values()) >= t:
                break
        self.absent = not self.objects
        fresh = {k: v for k, (v, stamp) in self.values.items() if stamp >= t}
        return np.array([fresh.get(k, np.nan) for k in self.keys], float)
