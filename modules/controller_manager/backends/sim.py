"""Simulator back end: the simulator's hardware keys `<prefix>/hw/<part>/state|setpoint`.

The simulator offers what a drive offers: a position servo (`pos`, velocity-bounded), velocity
and torque. This back end maps the control-board modes onto them: `posd` → servo setpoints as
given; `pos` → a trapezoidal profile (reference speed and acceleration) generated here and sent
as servo setpoints every `update()`, as a drive's profile-position mode would; `vel` and `torq`
→ the same simulator modes; `idl` → zero torque. The hardware is lost (every joint faulted, its
readings stale) when its state has not come for more than `state_timeout` (the simulator killed
or stalled); meanwhile the profiles stand still and nothing is sent, and when the state comes back
the profiles start from where the joints are then, so nothing planned before the loss moves the
arm. A stall of this process itself is not taken for a loss (as the CAN back end's heartbeat
check does). `set_mode(j, idl)` is the recovery: it needs the state to be coming again.
"""
from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence

import numpy as np

from modules.controller_manager.backends.base import Backend, BackendError, JointReading, PartContext, Setting
from shared.robot.profile import trapezoid_step
from shared.bus import Node
from shared.bus.node import BurstLog
from shared.contracts import keys
from shared.contracts.board import JointCommand, JointState, Mode
from shared.robot.model import Joint

log = logging.getLogger(__name__)

HW_MODE = {Mode.POS: Mode.POS, Mode.POSD: Mode.POS, Mode.VEL: Mode.VEL, Mode.TORQ: Mode.TORQ, Mode.IDL: Mode.TORQ}
"""The hardware mode (one of HW_MODES) each board mode is built on."""


class SimBackend(Backend):
    """One part of the simulated robot, reached over the bus. `state_timeout` (s) is long enough that
    a simulator stalled by a loaded machine only pauses a trajectory (the board's `stale`), and short
    enough that a killed one is a loss within a couple of seconds."""

    kind = "sim"

    def __init__(self, joints: Sequence[Joint], node: Node, part: str, prefix: str = "teoSim",
                 ref_speed: float = 10.0, ref_acceleration: float = 10.0, state_timeout: float = 1.5,
                 open_timeout: float = 10.0) -> None:
        super().__init__(joints)
        self.node, self.part = node, part
        self.state_key, self.setpoint_key = keys.hw_state(prefix, part), keys.hw_setpoint(prefix, part)
        self.state_timeout, self.open_timeout = state_timeout, open_timeout
        self.modes = [Mode.POS] * self.dof
        self.ref_speed = np.full(self.dof, float(ref_speed))
        self.ref_acceleration = np.full(self.dof, float(ref_acceleration))
        self._lock = threading.Lock()
        self._profile_pos = np.zeros(self.dof)      # where the pos-mode profile is (deg)
        self._profile_vel = np.zeros(self.dof)
        self._profile_target = np.zeros(self.dof)
        self._last_update = time.monotonic()
        self._received_at = 0.0
        self._valid: JointState | None = None      # the newest well-formed hardware state
        self.rejected_states = 0
        self._warn = BurstLog(log)
        self._judge_after = 0.0       # no loss judged before (this process stalled until just now)
        self._lost = False
        self._sub = None
        self._pub = None

    @classmethod
    def for_part(cls, context: PartContext, *, hw_prefix: str | None) -> SimBackend:
        """The part's hardware keys under `hw_prefix` (the simulator's prefix; the manager's own if None)."""
        return cls(context.part.joints, node=context.node, part=context.part.name,
                   prefix=hw_prefix or context.prefix)

    def open(self) -> None:
        self._sub = self.node.subscriber(self.state_key, JointState, depth=1, on_message=self._on_state)
        self._pub = self.node.publisher(self.setpoint_key, JointCommand, latched=False)
        deadline = time.monotonic() + self.open_timeout
        while self._valid is None:
            if time.monotonic() > deadline:
                raise BackendError(f"no hardware state on {self.state_key} within {self.open_timeout:g} s "
                                   "(is the simulator running with this prefix and namespace?)")
            time.sleep(0.01)
        self._pub.wait_matching(self.open_timeout)
        state = self._valid
        with self._lock:
            self._profile_pos = np.clip(np.asarray(state.position, float), self.lower, self.upper)
            self._profile_target = self._profile_pos.copy()
        self._send("pos", self._profile_pos, list(range(self.dof)))

    def _on_state(self, state: JointState) -> None:
        """Keeps the newest state that is one finite value per joint (velocities and torques may be
        absent); anything else is counted and logged, never read, so a wrong or spoofed sample can
        neither crash the board nor reach its state stream."""
        if why := self._invalid(state):
            self.rejected_states += 1
            self._warn(f"{self.state_key}: ignored a hardware state: {why} [{self.rejected_states} so far]")
            return
        self._valid, self._received_at = state, time.monotonic()

    def _invalid(self, state: JointState) -> str | None:
        for name in ("position", "velocity", "torque"):
            values = np.asarray(getattr(state, name))
            if values.ndim != 1 or len(values) not in ((self.dof,) if name == "position" else (0, self.dof)):
                return f"{name} of shape {values.shape} for {self.dof} joints"
            if not np.issubdtype(values.dtype, np.number) or not np.all(np.isfinite(values)):
                return f"{name} {values.tolist()} is not finite numbers"
        return None

    def _state(self) -> JointState:
        if self._valid is None:
            raise BackendError(f"{self.state_key}: back end not open")
        return self._valid

    def read(self) -> JointReading:
        s = self._state()
        zeros = np.zeros(self.dof)
        return JointReading(position=np.asarray(s.position, float),
                            velocity=np.asarray(s.velocity, float) if len(s.velocity) == self.dof else zeros,
                            torque=np.asarray(s.torque, float) if len(s.torque) == self.dof else zeros,
                            modes=list(self.modes), stamp=s.stamp, faults=(faults := self.faults()),
                            stale=faults)

    def set_mode(self, j: int, mode: Mode) -> None:
        mode = Mode(mode)
        here = float(np.clip(self._state().position[j], self.lower[j], self.upper[j]))   # a hold, inside the limits
        with self._lock:
            self.modes[j] = mode
            self._profile_pos[j] = self._profile_target[j] = here
            self._profile_vel[j] = 0.0
        if mode in (Mode.POS, Mode.POSD):
            self._send("pos", [here], [j])
        else:
            self._send(HW_MODE[mode], [0.0], [j])

    def _write(self, mode: Mode, values: np.ndarray, joints: list[int]) -> None:
        for j in joints:
            if self.modes[j] != mode:
                raise BackendError(f"joint {j} ({self.joints[j].name}) is in {self.modes[j].value}, not {mode.value}")
        if mode == Mode.POS:
            with self._lock:
                self._profile_target[joints] = values
            return
        self._send(HW_MODE[mode], values, joints)

    def update(self) -> None:
        """Advance the `pos`-mode profiles and send their servo setpoints."""
        now = time.monotonic()
        if now - self._last_update > self.state_timeout / 2:      # this process stalled, not the hardware
            self._judge_after = now + self.state_timeout
        dt, self._last_update = min(now - self._last_update, 0.1), now
        lost = bool(self.faults())
        with self._lock:
            if lost:                           # the profiles stand still: nothing runs on after the loss
                self._profile_target[:] = self._profile_pos
                self._profile_vel[:] = 0.0
                self._lost = True
                return
            if self._lost:                     # back: start again from where the joints are now
                self._profile_pos = np.clip(np.asarray(self._state().position, float), self.lower, self.upper)
                self._profile_target = self._profile_pos.copy()
                self._profile_vel[:] = 0.0
                self._lost = False
            active = [j for j, m in enumerate(self.modes) if m == Mode.POS]
            if not active:
                return
            pos, vel = trapezoid_step(self._profile_pos, self._profile_vel, self._profile_target,
                                      self.ref_speed, self.ref_acceleration, dt)
            self._profile_pos[active], self._profile_vel[active] = pos[active], vel[active]
            values = self._profile_pos[active].copy()
        self._send("pos", values, active)

    def _send(self, hw_mode: Mode, values: Sequence[float] | np.ndarray, joints: list[int]) -> None:
        if self._pub is None:
            raise BackendError(f"{self.setpoint_key}: back end not open")
        self.check_limits(Mode(hw_mode), values, joints)          # the last guard before the hardware
        self._pub.put(JointCommand(mode=hw_mode, values=np.asarray(values, float), joints=joints,
                                       stamp=time.time()))

    def set_ref_speed(self, j: int, speed: float) -> None:
        self.check_limits(Setting.SPEED, [speed], [j])
        self.ref_speed[j] = speed

    def set_ref_acceleration(self, j: int, acceleration: float) -> None:
        self.check_limits(Setting.ACCELERATION, [acceleration], [j])
        self.ref_acceleration[j] = acceleration

    def status(self) -> dict[str, object]:
        return {"hardware_states_rejected": self.rejected_states}

    def faults(self) -> dict[int, str]:
        now = time.monotonic()
        age = now - self._received_at
        if self._received_at and age > self.state_timeout and now >= self._judge_after:
            return {j: f"no hardware state on {self.state_key} for {age:.2f} s" for j in range(self.dof)}
        return {}

    def close(self) -> None:
        """Leave the joints holding where they are (the simulator keeps its last servo setpoints)."""
        if self._pub is not None and self._valid is not None and not self.faults():
            self._send("pos", np.clip(self._state().position, self.lower, self.upper), list(range(self.dof)))
