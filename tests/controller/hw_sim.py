"""The simulator's hardware keys served from a real DART `SimWorld` in this process.

Stands in for the dart_sim module's process in the controller tests: the same world class,
stepped in real time, `teoSim/hw/<part>/state` published every 10 ms and setpoints applied.
Every setpoint received is kept, so tests can check that nothing out of limits got through.
`lose()` and `restore()` stand for the simulator killed and started again: meanwhile no state is
published and setpoints are dropped unseen, while the world goes on holding its servo setpoints.
"""
from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from modules.controller_manager.backends import make_backend
from modules.controller_manager.cartesian import CartesianControl
from modules.controller_manager.control_board import ControlBoard
from shared.scene import SceneSpec
from shared.sim.world import SimWorld
from shared.bus import Node, join
from shared.contracts.board import JointCommand, JointState
from shared.robot import load_robot
from tests.support import Bus


class SimHardware:
    def __init__(self, node: Node, prefix: str = "teoSim", parts: tuple[str, ...] = ("leftArm",),
                 period: float = 0.01) -> None:
        self.world = SimWorld(load_robot("teo"), SceneSpec())
        self.period, self.parts = period, parts
        self.setpoints: list[tuple[str, JointCommand]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._reachable = threading.Event()
        self._reachable.set()
        self._pubs = {p: node.publisher(join(prefix, "hw", p, "state"), JointState) for p in parts}
        self._subs = [node.subscriber(join(prefix, "hw", p, "setpoint"), JointCommand, depth=64,
                                      on_message=lambda c, p=p: self._on_setpoint(p, c), latched=False)
                      for p in parts]
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _on_setpoint(self, part: str, cmd: JointCommand) -> None:
        if not self._reachable.is_set():
            return
        with self._lock:
            self.setpoints.append((part, cmd))
            self.world.command(part, cmd.mode, cmd.values, cmd.joints)

    def _run(self) -> None:
        steps = int(round(self.period / self.world.world.getTimeStep()))
        next_t = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                self.world.step(steps)
                states = {p: self.world.joint_state(p) for p in self.parts} if self._reachable.is_set() else {}
            for p, (q, qd, tau, modes) in states.items():
                self._pubs[p].put(JointState(names=[j.name for j in self.world.part(p).part.joints],
                                                 position=q, velocity=qd, torque=tau, mode=modes,
                                                 stamp=time.time()))
            next_t += self.period
            self._stop.wait(max(0.0, next_t - time.monotonic()))

    def lose(self) -> None:
        self._reachable.clear()

    def restore(self) -> None:
        self._reachable.set()

    def positions(self, part: str = "leftArm") -> np.ndarray:
        with self._lock:
            return self.world.positions(part)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


ARM = load_robot("teo").part("leftArm")


class Rig:
    """Simulated hardware + a control board (and Cartesian server) updated at 100 Hz + a client."""

    def __init__(self, bus: Bus, parts: tuple[str, ...] = ("leftArm",), **board: Any) -> None:
        """`parts`: what the simulated hardware serves (the board is leftArm's); `board`: its options."""
        self.hw = SimHardware(bus.node("hwsim"), parts=parts)
        node = bus.node("cm")
        self.board = ControlBoard(node, "teoSim", "leftArm",
                                  make_backend("sim", ARM.joints, node=node, part="leftArm"), **board)
        self.board.open()
        self.cart = CartesianControl(node, "teoSim", ARM, self.board)
        self.cart.open()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()
        self.client_node = bus.node("console")
        self.rpc = self.client_node.client("teoSim/leftArm/rpc", timeout=5.0)
        self.cartesian = self.client_node.client("teoSim/leftArm/CartesianControl/rpc", timeout=10.0)

    def _loop(self) -> None:
        while not self._stop.wait(0.01):
            self.board.update()

    def hw_values(self, mode: str) -> np.ndarray:
        """Every value the hardware received in `mode` (hw mode names: pos, vel, torq)."""
        vals = [np.asarray(c.values, float) for p, c in self.hw.setpoints if c.mode == mode]
        return np.concatenate(vals) if vals else np.zeros(0)

    def close_board(self) -> None:
        """The board's process ends: its loop, its servers and its session (the hardware stays)."""
        if not self._stop.is_set():
            self.cart.close()
            self._stop.set()
            self._thread.join(timeout=2.0)
            self.board.close()
            self.board.node.close()

    def close(self) -> None:
        self.close_board()
        self.hw.close()
