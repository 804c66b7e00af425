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
`tracker/<object>/features` (any object: the marker's x y z, a surface's % painted), from the
camera too.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from shared.bus import Node, RpcError
from shared.bus import messages as msg

from .features import FeatureMap, canonical


class PerformanceError(RuntimeError):
    """The winner could not be performed (no controller, refused command, arm never settled)."""


@dataclass(frozen=True)
class Performance:
    measured: np.ndarray            # [P, F] from the simulator's scene after each point
    camera: np.ndarray | None       # [P, F] from the camera tracker, None when no tracker answered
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
        sim = self.node.client(f"{self.prefix}/sim/rpc", timeout=5.0)
        board = self.node.client(f"{self.prefix}/{self.part}/rpc", timeout=5.0)
        state = self.node.subscriber(f"{self.prefix}/{self.part}/state", msg.JointState, depth=4)
        command = self.node.publisher(f"{self.prefix}/{self.part}/command", msg.JointCommand, latched=False)
        tracker = self.node.subscriber("tracker/*/features", msg.Features, depth=64, latched=False)
        seen: dict[str, float] = {}
        try:
            sim.call("reset")
            dof = len(start)
            for j in range(dof):
                board.call("set", "icmd", "cmod", j, "posd")
            self._settle(state, command, start, cancel)
            poses = self.expand(start, trajectory)
            measured, camera, reached = [], [], []
            previous = start
            for target in poses:
                steps = max(1, int(round(self.duration(previous, target) * self.rate)))
                for s in range(1, steps + 1):
                    if cancel.is_set():
                        raise PerformanceError("cancelled")
                    command.put(msg.JointCommand(mode="posd", values=previous + (target - previous) * s / steps))
                    time.sleep(1.0 / self.rate)
                reached.append(self._settle(state, command, target, cancel))
                scene = sim.call("scene")
                xyz = 1000.0 * np.asarray(scene["objects"].get(self.held, [np.nan] * 3), float)
                measured.append(self.features.row(xyz, float(scene["percent"]), scene["order"]))
                camera.append(self._camera(tracker, seen))
                previous = target
            have_camera = all(c is not None for c in camera)
            return Performance(np.array(measured), np.array(camera) if have_camera else None,
                               np.array(reached), list(scene["order"]))
        except RpcError as exc:
            raise PerformanceError(f"performing on {self.prefix}/{self.part}: {exc}") from None

    def _settle(self, state, command, target: np.ndarray, cancel: threading.Event) -> np.ndarray:
        """Keeps streaming `target` until the arm is within tolerance of it; returns the reached pose."""
        deadline = time.monotonic() + self.settle_timeout
        while not cancel.is_set():
            command.put(msg.JointCommand(mode="posd", values=np.asarray(target, float)))
            state.next(timeout=1.0 / self.rate)          # wait for a fresh state sample
            now = state.latest()
            if now is not None and np.abs(now.position - target).max() <= self.settle_tolerance:
                return np.asarray(now.position, float)
            if time.monotonic() > deadline:
                pos = None if now is None else np.round(now.position, 1).tolist()
                raise PerformanceError(f"{self.prefix}/{self.part} did not reach {np.round(target, 1).tolist()} "
                                       f"within {self.settle_timeout:g} s (at {pos})")
        raise PerformanceError("cancelled")

    def _camera(self, tracker, seen: dict[str, float]) -> np.ndarray | None:
        """The action's features as the camera tracker last saw them, if it sees all of them."""
        while (item := tracker.next(timeout=0)) is not None:
            if item.msg.valid:
                seen.update(zip(map(canonical, item.msg.names), np.asarray(item.msg.values, float).tolist()))
        if not all(k in seen for k in self.features.keys):
            return None
        return np.array([seen[k] for k in self.features.keys])
