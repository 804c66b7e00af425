"""The simulator's hardware keys served from a real DART `SimWorld` in this process.

Stands in for the dart_sim module's process in the controller tests: the same world class,
stepped in real time, `teoSim/hw/<part>/state` published every 10 ms and setpoints applied.
Every setpoint received is kept, so tests can check that nothing out of limits got through.
"""
from __future__ import annotations

import threading
import time

import numpy as np

from shared.scene import SceneSpec
from shared.sim.world import SimWorld
from shared.bus import Node, join
from shared.contracts.board import JointCommand, JointState
from shared.robot import load_robot


class SimHardware:
    def __init__(self, node: Node, prefix: str = "teoSim", parts: tuple[str, ...] = ("leftArm",),
                 period: float = 0.01) -> None:
        self.world = SimWorld(load_robot("teo"), SceneSpec())
        self.period, self.parts = period, parts
        self.setpoints: list[tuple[str, JointCommand]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._pubs = {p: node.publisher(join(prefix, "hw", p, "state"), JointState) for p in parts}
        self._subs = [node.subscriber(join(prefix, "hw", p, "setpoint"), JointCommand, depth=64,
                                      on_message=lambda c, p=p: self._on_setpoint(p, c), latched=False)
                      for p in parts]
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _on_setpoint(self, part: str, cmd: JointCommand) -> None:
        with self._lock:
            self.setpoints.append((part, cmd))
            self.world.command(part, cmd.mode, cmd.values, cmd.joints)

    def _run(self) -> None:
        steps = int(round(self.period / self.world.world.getTimeStep()))
        next_t = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                self.world.step(steps)
                states = {p: self.world.joint_state(p) for p in self.parts}
            for p, (q, qd, tau, modes) in states.items():
                self._pubs[p].put(JointState(names=[j.name for j in self.world.part(p).part.joints],
                                                 position=q, velocity=qd, torque=tau, mode=modes,
                                                 stamp=time.time()))
            next_t += self.period
            self._stop.wait(max(0.0, next_t - time.monotonic()))

    def positions(self, part: str = "leftArm") -> np.ndarray:
        with self._lock:
            return self.world.positions(part)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
