"""Cartesian control of one arm over its control board, after TEO's BasicCartesianControl.

Key `<prefix>/<part>/CartesianControl/rpc`. Poses are `[x y z rx ry rz]`: metres and a scaled
axis-angle in radians, in the root frame, of the tool point (HN, then the `tool` frame).
`movj` solves IK and makes a joint-space `pos` move with per-joint speeds so that all joints
arrive together; `movl` follows a straight line (position lerp, orientation slerp, smooth time
law) with IK each `cpcp` period streamed as `posd`; `movv` integrates a constant twist through
the Jacobian pseudo-inverse. Every joint value and profile setting passes the board's one check;
a fault or an engaged emergency stop refuses a motion before it starts, and a running one stops
at the board's first refusal.
"""
from __future__ import annotations

import dataclasses
import math
import threading
import time
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from modules.controller_manager.backends.base import Setting
from modules.controller_manager.control_board import ControlBoard
from shared.bus import Node, RpcError, Vocabulary
from shared.contracts import keys
from shared.contracts.board import Mode
from shared.contracts.cartesian import FRAMES, IDLE, MOVJ, MOVL, MOVV
from shared.robot import fk, ik, jacobian, matrix_to_pose, pose_to_matrix
from shared.robot.model import Part



class CartesianControl:
    """Cartesian RPC server of one arm; motions run on one worker thread, `stop` ends them."""

    def __init__(self, node: Node, prefix: str, part: Part, board: ControlBoard) -> None:
        self.node, self.board = node, board
        self.part = part
        self.key = keys.cartesian_rpc(prefix, part.name)
        self.params: dict[str, Any] = {"cptd": 2.0, "cpts": 0.05, "cpcp": 0.05,
                                       "cpwp": 0.03, "cpf": "cpfb"}
        self.state = IDLE
        self._tool = np.eye(4)
        self._halt = threading.Event()
        self._worker: threading.Thread | None = None
        self.vocabulary = Vocabulary(status=self.status)

    def open(self) -> None:
        v = self.vocabulary
        pose = "X Y Z RX RY RZ"
        v.add("stat", self.stat, help="state vocab, tool pose (m, scaled axis-angle rad), timestamp", read=True)
        v.add("inv", self.inv, help="IK: joint values (deg) for a pose, no motion", args=pose, read=True)
        v.add("movj", lambda *x: self._ok(self.movj(x)), help="joint-space move to a pose", args=pose)
        v.add("relj", lambda *x: self._ok(self.movj(x, relative=True)), help="joint-space move by a pose "
              "offset (frame cpf)", args=pose)
        v.add("movl", lambda *x: self._ok(self.movl(x)), help="straight-line move to a pose", args=pose)
        v.add("movv", lambda *x: self._ok(self.movv(x)), help="constant twist (m/s, rad/s; frame cpf)",
              args="VX VY VZ WX WY WZ")
        v.add("stop", lambda: self._ok(self.stop()), help="stop and hold position")
        v.add("wait", self.wait, help="wait until the motion ends (timeout s, 0 = none)", args="[T]",
              read=True, timeout=600.0)
        v.add("tool", lambda *x: self._ok(self.set_tool(x)), help="tool frame after HN", args=pose)
        v.add("get", self.get, help="get cptd|cpts|cpcp|cpwp|cpf", args="KEY", read=True)
        v.add("set", lambda key, value: self._ok(self.set(key, value)), help="set a parameter", args="KEY VALUE")
        v.add("get prms", lambda: [[k, val] for k, val in self.params.items()], help="all parameters", read=True)
        v.add("set prms", self._set_prms, help="set several parameters", args="((KEY VALUE) …)")
        self.node.serve(self.key, self.vocabulary)

    def close(self) -> None:
        self._halt.set()
        if self._worker is not None:
            self._worker.join(timeout=1.0)

    @staticmethod
    def _ok(_: object = None) -> str:
        return "ok"

    # -- kinematics helpers -------------------------------------------------------------------
    @property
    def chain(self) -> Part:
        return dataclasses.replace(self.part, tool=self.part.tool @ self._tool)

    def _q(self) -> np.ndarray:
        return self.board.backend.read().position

    def _pose(self, words: tuple[Any, ...] | list[Any]) -> np.ndarray:
        try:
            values = np.asarray([float(w) for w in words])
            return pose_to_matrix(values)
        except (TypeError, ValueError) as exc:
            raise RpcError(f"{self.key}: {exc}") from None

    def _solve(self, T: np.ndarray, q0: np.ndarray) -> np.ndarray:
        result = ik(self.chain, T, q0)
        if not result.converged:
            raise RpcError(f"{self.key}: pose out of reach within joint limits (best: "
                           f"{result.position_error * 1000:.1f} mm, {np.degrees(result.orientation_error):.1f} deg off)")
        return result.q_deg

    def _target(self, words: tuple[Any, ...], relative: bool) -> np.ndarray:
        T = self._pose(words)
        if not relative:
            return T
        current = fk(self.chain, self._q())
        if self.params["cpf"] == "cpft":
            return current @ T
        out = current.copy()
        out[:3, 3] += T[:3, 3]
        out[:3, :3] = T[:3, :3] @ current[:3, :3]
        return out

    # -- commands --------------------------------------------------------------------------------
    def stat(self) -> list[Any]:
        return [self.state, *matrix_to_pose(fk(self.chain, self._q())).tolist(), time.time()]

    def inv(self, *words: Any) -> list[float]:
        return self._solve(self._pose(words), self._q()).tolist()

    def _modes(self, mode: Mode) -> None:
        for j in range(self.board.dof):
            if self.board.modes[j] != mode:
                self.board.set_mode(j, mode.value)

    def movj(self, words: tuple[Any, ...], relative: bool = False) -> None:
        self.stop()
        self.board.check_commandable()
        q0 = self._q()
        q1 = self._solve(self._target(words, relative), q0)
        dq = np.abs(q1 - q0)
        duration = max(float(self.params["cptd"]), float(np.max(dq / self.board.backend.max_velocity)))
        self._modes(Mode.POS)
        for j in range(self.board.dof):
            speed = min(max(dq[j] / duration, 0.1), self.board.joints[j].max_velocity)
            self.board.set_reference(Setting.SPEED, j, speed)
            self.board.set_reference(Setting.ACCELERATION, j,
                                     min(4.0 * speed / duration, self.board.backend.max_acceleration[j]))
        self.board.command(Mode.POS, q1)
        self.state = MOVJ

    def movl(self, words: tuple[Any, ...]) -> None:
        self.stop()
        self.board.check_commandable()
        q0 = self._q()
        T0, T1 = fk(self.chain, q0), self._pose(words)
        q_end = self._solve(T1, q0)                   # refuse unreachable targets before moving
        distance = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
        duration = max(float(self.params["cptd"]), distance / float(self.params["cpts"]))
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix([T0[:3, :3], T1[:3, :3]]))
        self._modes(Mode.POSD)

        def follow() -> None:
            start, q = time.monotonic(), q0
            while not self._halt.is_set():
                t = min((time.monotonic() - start) / duration, 1.0)
                s = t * t * (3.0 - 2.0 * t)
                T = np.eye(4)
                T[:3, 3] = (1.0 - s) * T0[:3, 3] + s * T1[:3, 3]
                T[:3, :3] = slerp([s]).as_matrix()[0]
                result = ik(self.chain, T, q, restarts=0)
                q = q_end if t >= 1.0 else result.q_deg
                self.board.command(Mode.POSD, q)
                if t >= 1.0:
                    break
                self._halt.wait(float(self.params["cpcp"]))
        self._start(MOVL, follow)

    def movv(self, words: tuple[Any, ...]) -> None:
        try:
            twist = np.asarray([float(w) for w in words])
        except (TypeError, ValueError):
            raise RpcError(f"{self.key}: movv takes 6 numbers (m/s, rad/s)") from None
        if twist.shape != (6,) or not np.all(np.isfinite(twist)):
            raise RpcError(f"{self.key}: movv takes 6 finite numbers (m/s, rad/s)")
        self.stop()
        self.board.check_commandable()
        self._modes(Mode.POSD)

        def integrate() -> None:
            q, period = self._q(), float(self.params["cpcp"])
            while not self._halt.is_set():
                v = twist
                if self.params["cpf"] == "cpft":
                    R = fk(self.chain, q)[:3, :3]
                    v = np.concatenate([R @ twist[:3], R @ twist[3:]])
                qdot = np.linalg.pinv(jacobian(self.chain, q)) @ v
                q = np.clip(q + np.degrees(qdot) * period, self.part.lower, self.part.upper)
                self.board.command(Mode.POSD, q)
                self._halt.wait(period)
        self._start(MOVV, integrate)

    def _start(self, state: str, body: Any) -> None:
        def run() -> None:
            try:
                body()
            except RpcError as exc:
                self.board.node.log.warning("%s: %s stopped: %s", self.key, state, exc)
            finally:
                if self.state == state:
                    self.state = IDLE
        self._halt.clear()
        self.state = state
        self._worker = threading.Thread(target=run, name=f"cartesian:{self.part.name}", daemon=True)
        self._worker.start()

    def stop(self) -> None:
        self._halt.set()
        if self._worker is not None and self._worker is not threading.current_thread():
            self._worker.join(timeout=2.0)
            self._worker = None
        if self.state != IDLE:
            self.board.stop()
        self.state = IDLE

    def _busy(self) -> bool:
        if self.state == MOVJ:
            if all(self.board.motion_done(j) for j in range(self.board.dof)):
                self.state = IDLE
            return self.state == MOVJ
        return self.state != IDLE

    def status(self) -> dict[str, Any]:
        return {"state": self.state, "params": dict(self.params), "tool": matrix_to_pose(self._tool).tolist()}

    def wait(self, timeout: Any = 0.0) -> str:
        try:
            timeout = float(timeout)
        except (TypeError, ValueError):
            timeout = math.nan
        if not 0 <= timeout < math.inf:
            raise RpcError(f"{self.key}: wait takes seconds (a number ≥ 0; 0 waits as long as it moves)")
        deadline = time.monotonic() + timeout if timeout else None
        while self._busy():
            if deadline is not None and time.monotonic() > deadline:
                raise RpcError(f"{self.key}: still moving ({self.state}) after {timeout:g} s")
            time.sleep(float(self.params["cpwp"]))
        return "ok"

    def set_tool(self, words: tuple[Any, ...]) -> None:
        self._tool = self._pose(words)

    def get(self, key: str) -> Any:
        if not isinstance(key, str) or key not in self.params:
            raise RpcError(f"{self.key}: unknown parameter {key!r}; known: {', '.join(self.params)}")
        return self.params[key]

    def set(self, key: str, value: Any) -> None:
        if not isinstance(key, str) or key not in self.params:
            raise RpcError(f"{self.key}: unknown parameter {key!r}; known: {', '.join(self.params)}")
        if key == "cpf":
            if value not in FRAMES:
                raise RpcError(f"{self.key}: cpf is one of {', '.join(FRAMES)}")
            self.params[key] = value
            return
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise RpcError(f"{self.key}: {key} takes a number, got {value!r}") from None
        if not np.isfinite(number) or number <= 0:
            raise RpcError(f"{self.key}: {key} must be positive, got {value!r}")
        self.params[key] = number

    def _set_prms(self, pairs: Any) -> str:
        if not isinstance(pairs, list) or not all(isinstance(p, list) and len(p) == 2 for p in pairs):
            raise RpcError(f"{self.key}: set prms takes ((key value) …)")
        for key, value in pairs:
            self.set(str(key), value)
        return "ok"
