"""The simulator module: the live DART world on the bus under the `teoSim` prefix.

Keys: `<prefix>/hw/<part>/state` (JointState, every update) and `/setpoint` (JointCommand),
`<prefix>/sim/rpc` (word RPC), `<prefix>/scene/state` (SceneState), `<prefix>/xtion/rgb|depth`
(Image, from a camera thread), `<prefix>/rollout` and `<prefix>/rollout/<name>` (rollouts on a
snapshot of the live world; `rollout_worker` serves them without a live world). The world
advances in real time by whole 1 ms steps. A setpoint that `SimWorld.command` refuses (non-finite,
outside a joint's limits, an unknown mode, part or joint) never reaches DART: it is counted per
part (`status`: rejected) and logged at most once a second.
"""
from __future__ import annotations

import argparse
import sys
import threading
import time
from typing import Any

import numpy as np

from shared.bus import RpcError, Vocabulary
from shared.bus.node import BurstLog
from shared.contracts import keys
from shared.contracts.board import JointCommand, JointState
from shared.contracts.camera import Image
from shared.contracts.rollouts import ROLLOUT_TIMEOUT, RolloutReply, RolloutRequest
from shared.contracts.sim import SceneState
from shared.module import Module
from shared.robot import load_robot
from shared.scene import load_scene
from shared.sim.camera import DepthCamera
from shared.sim.rollout import Rollout, choose_kinematics
from shared.sim.world import CommandError, SimWorld

MAX_CATCH_UP = 50          # steps per update at most: a stalled process slows down, never bursts


class DartSim(Module):
    """DART simulator of TEO: hardware keys, scene RPC, RGB-D camera, rollouts."""
    name = "dart_sim"
    period = 0.01

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--scene", default="paint_wall", help="scene name in apps/scenes or a path")
        parser.add_argument("--no-camera", action="store_true", help="do not render the Xtion")

    def configure(self, args: argparse.Namespace) -> None:
        sys.setswitchinterval(0.0005)       # the camera thread waits less for the GIL behind DART steps
        scene = load_scene(args.scene)
        self.world = SimWorld(load_robot(scene.robot), scene)
        self.lock = threading.RLock()
        self.running = True
        self.rejected = {p: 0 for p in self.world.parts}
        self._warn = BurstLog(self.log)
        self.rollout = Rollout(choose_kinematics(self.world.skel, self.world.robot))
        self.node.serve_typed(keys.rollout_worker(self.prefix, args.name), RolloutRequest, self._rollout,
                             timeout=ROLLOUT_TIMEOUT)
        self.node.serve_typed(keys.rollout(self.prefix), RolloutRequest, self._rollout, timeout=ROLLOUT_TIMEOUT)
        self._wall_t0 = self._sim_t0 = None
        self.states = {p: self.node.publisher(keys.hw_state(self.prefix, p), JointState) for p in self.world.parts}
        self.setpoints = self.node.subscriber(keys.hw_setpoint(self.prefix, "*"), JointCommand, depth=64,
                                              latched=False)
        self.scene_pub = self.node.publisher(keys.scene_state(self.prefix), SceneState)
        self.camera: DepthCamera | None = None
        self.node.serve(keys.sim_rpc(self.prefix), self._vocabulary())
        self._camera_stop = threading.Event()
        self.frames = 0
        if not args.no_camera:
            self.rgb_pub = self.node.publisher(keys.camera(self.prefix, "rgb"), Image)
            self.depth_pub = self.node.publisher(keys.camera(self.prefix, "depth"), Image)
            self.camera = DepthCamera(scene.camera, self.world.camera_mount())
            self._camera = threading.Thread(target=self._camera_loop, name="xtion", daemon=True)
            self._camera.start()

    # -- periodic ------------------------------------------------------------------------------
    def update(self) -> None:
        while (item := self.setpoints.next(timeout=0)) is not None:
            part = item.key.split("/")[-2]
            try:
                with self.lock:
                    self.world.command(part, item.msg.mode, item.msg.values, item.msg.joints)
            except CommandError as exc:
                key = part if part in self.world.parts else "unknown part"
                self.rejected[key] = self.rejected.get(key, 0) + 1
                self._warn(f"{item.key}: refused setpoint: {exc}")
        with self.lock:
            now = time.monotonic()
            if not self.running or self._wall_t0 is None:
                self._wall_t0, self._sim_t0 = now, self.world.time
            due = self._sim_t0 + (now - self._wall_t0) - self.world.time
            steps = min(int(due / self.world.world.getTimeStep()), MAX_CATCH_UP) if self.running else 0
            if steps >= MAX_CATCH_UP:          # fell behind: drop the debt rather than burst
                self._wall_t0, self._sim_t0 = now, self.world.time + steps * self.world.world.getTimeStep()
            self.world.step(steps)
            stamp = time.time()
            for part, pub in self.states.items():
                pos, vel, tau, modes = self.world.joint_state(part)
                pub.put(JointState(names=list(self.world.part(part).part.joint_names), position=pos,
                                       velocity=vel, torque=tau, mode=modes, stamp=stamp))
            if self.updates % 10 == 0:
                self.scene_pub.put(self._scene_state())

    def _camera_loop(self) -> None:
        period = 1.0 / self.camera.spec.rate
        next_t = time.monotonic()
        while not self._camera_stop.is_set():
            with self.lock:
                prims = self.world.primitives()
            rgb, depth = self.camera.render(prims)
            stamp = time.time()
            h, w = depth.shape
            self.rgb_pub.put(Image(width=w, height=h, encoding="rgb8", data=rgb, stamp=stamp, frame="xtion"))
            self.depth_pub.put(Image(width=w, height=h, encoding="mono16", data=depth, stamp=stamp,
                                         frame="xtion"))
            self.frames += 1
            next_t += period
            if next_t < time.monotonic() - period:     # over a frame behind: drop the debt, no burst
                next_t = time.monotonic()
            self._camera_stop.wait(max(next_t - time.monotonic(), 0.0))

    # -- RPC -----------------------------------------------------------------------------------
    def _vocabulary(self) -> Vocabulary:
        v = Vocabulary(status=self.status)
        v.add("reset", self._locked(self.world.reset), help="robot to zero, objects and wall as in the scene")
        v.add("pause", lambda: self._run(False), help="stop the clock")
        v.add("run", lambda: self._run(True), help="run in real time")
        v.add("step", self._step, help="advance N steps of 1 ms (paused)", args="N")
        v.add("set pose", self._set_pose, args="OBJ X Y Z [ROLL PITCH YAW]",
              help="move object OBJ to x y z (m, root frame), turned to roll pitch yaw (deg, fixed axes x y z) "
                   "or keeping its orientation")
        v.add("get pose", self._get_pose, help="object position (m) and roll pitch yaw (deg)", args="OBJ", read=True)
        v.add("attach", lambda o, p: self._locked(self.world.attach)(str(o), str(p)),
              help="put object OBJ in the hand of PART", args="OBJ PART")
        v.add("detach", lambda o: self._locked(self.world.detach)(str(o)), help="release object OBJ", args="OBJ")
        v.add("scene", lambda: self._scene_state().words(), help="painted squares, order, %, object positions",
              read=True)
        v.add("camera", self._camera_pose, help="root ← optical frame of the Xtion (4×4, m): a tracker's extrinsics",
              read=True)
        return v

    def _camera_pose(self) -> list[list[float]]:
        if self.camera is None:
            raise RpcError("this simulator runs without a camera (--no-camera)")
        return self.camera.pose.tolist()

    def _locked(self, fn):
        def call(*args: Any) -> Any:
            with self.lock:
                try:
                    result = fn(*args)
                except CommandError as exc:
                    raise RpcError(str(exc)) from None
            return "ok" if result is None else result
        return call

    def _run(self, running: bool) -> str:
        with self.lock:
            self.running, self._wall_t0 = running, None
        return "running" if running else "paused"

    def _step(self, n: int) -> float:
        if not isinstance(n, int) or not 0 < n <= 100_000:
            raise RpcError(f"step N: N must be an integer in 1..100000, got {n!r}")
        with self.lock:
            if self.running:
                raise RpcError("step needs the simulation paused ('pause' first)")
            self.world.step(n)
            return self.world.time

    def _set_pose(self, obj: str, *numbers: Any) -> str:
        if len(numbers) not in (3, 6) or not all(isinstance(c, (int, float)) for c in numbers):
            raise RpcError(f"set pose {obj}: needs x y z (m) and optionally roll pitch yaw (deg), all numbers; "
                           f"got {' '.join(map(repr, numbers))}")
        rpy = np.array(numbers[3:], float) if len(numbers) == 6 else None
        return self._locked(self.world.set_pose)(str(obj), np.array(numbers[:3], float), rpy)

    def _get_pose(self, obj: str) -> list[float]:
        pose = lambda name: np.concatenate([self.world.pose(name), self.world.orientation(name)]).tolist()
        return self._locked(pose)(str(obj))

    def _scene_state(self) -> SceneState:
        with self.lock:
            wall = self.world.wall
            names = sorted(self.world.objects)
            return SceneState(squares=len(wall.centres) if wall else 0, order=list(wall.order) if wall else [],
                              percent=wall.percent if wall else 0.0, objects=names,
                              positions=np.array([self.world.pose(n) for n in names]).reshape(-1, 3),
                              held=dict(self.world.held), time=self.world.time, stamp=time.time())

    def _rollout(self, request: RolloutRequest) -> RolloutReply:
        with self.lock:
            snap = self.world.snapshot()
        reply = self.rollout.run(request, snap)
        reply.workers = [self.args.name]
        return reply

    def status(self) -> dict[str, Any]:
        return {"time": self.world.time, "running": self.running, "rejected": dict(self.rejected),
                "frames": self.frames}

    def interrupt(self) -> None:
        self._camera_stop.set()

    def close(self) -> None:
        if hasattr(self, "_camera"):
            self._camera.join(timeout=2.0)
