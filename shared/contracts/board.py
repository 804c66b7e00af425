"""The control board, after YARP's IControlMode / IPositionControl / IEncoders headers: modes, the
joint state and command schemas, the hardware keys' subset of modes, and a thin typed client.

Served by the controller manager on `<prefix>/<part>/state|command|rpc`; the hardware under it
(the simulator, or CAN drives) speaks the same schemas on `<prefix>/hw/<part>/state|setpoint`
with the modes in `HW_MODES`.
"""
from __future__ import annotations

import enum
from typing import TYPE_CHECKING, Annotated, Any, Sequence

import msgspec
import numpy as np

from shared.bus.codec import message, unit
from shared.contracts import keys

if TYPE_CHECKING:
    from shared.bus.node import Node, Publisher, Subscriber

_EMPTY = np.zeros(0)


class Mode(enum.StrEnum):
    """Control modes of TEO's control boards (YARP vocab names)."""
    POS = "pos"     # point-to-point with reference speed and acceleration
    VEL = "vel"     # velocity (deg/s)
    POSD = "posd"   # streamed positions (deg)
    TORQ = "torq"   # joint torque (N·m)
    IDL = "idl"     # idle: no control action


HW_MODES = (Mode.POS, Mode.VEL, Mode.TORQ)
"""What hardware offers on `<prefix>/hw/<part>/setpoint`, as a drive does: a position servo,
velocity and torque; the board builds its other modes on these."""

FORCE_IDLE = "fidl"
"""YARP's VOCAB_CM_FORCE_IDLE, TEO's way out of a drive fault (`set icmd cmod J fidl`)."""


@message("cgda.JointState", 1)
class JointState(msgspec.Struct, kw_only=True):
    """A part's joints: positions, velocities, torques and control modes at one instant."""
    names: list[str]
    position: Annotated[np.ndarray, unit("deg")]
    velocity: Annotated[np.ndarray, unit("deg/s")] = msgspec.field(default_factory=lambda: _EMPTY)
    torque: Annotated[np.ndarray, unit("N·m")] = msgspec.field(default_factory=lambda: _EMPTY)
    mode: list[Mode] = msgspec.field(default_factory=list)
    stamp: Annotated[float, unit("s", "wall clock, since the epoch")] = 0.0


@message("cgda.JointCommand", 1)
class JointCommand(msgspec.Struct, kw_only=True):
    """References for some joints (all when `joints` is None) in one mode."""
    mode: Mode
    values: Annotated[np.ndarray, unit("deg | deg/s | N·m", "as the mode says")]
    joints: list[int] | None = None
    stamp: Annotated[float, unit("s")] = 0.0


class BoardClient:
    """A part's control board from another process: its keys and its joint vocabulary, typed."""

    def __init__(self, node: Node, prefix: str, part: str, timeout: float = 5.0) -> None:
        self.node, self.prefix, self.part = node, prefix, part
        self.rpc = node.client(keys.part_rpc(prefix, part), timeout=timeout)

    def state(self, depth: int = 4) -> Subscriber[JointState]:
        return self.node.subscriber(keys.part_state(self.prefix, self.part), JointState, depth=depth)

    def commands(self) -> Publisher[JointCommand]:
        return self.node.publisher(keys.part_command(self.prefix, self.part), JointCommand, latched=False)

    def axes(self) -> int:
        return int(self.rpc.call("get", "axes"))

    def encoders(self) -> np.ndarray:
        return np.asarray(self.rpc.call("get", "encs"), float)

    def modes(self) -> list[Mode]:
        return [Mode(m) for m in self.rpc.call("get", "icmd", "cmds")]

    def set_mode(self, joint: int, mode: Mode | str) -> None:
        self.rpc.call("set", "icmd", "cmod", joint, str(mode))

    def move(self, positions: Sequence[float]) -> None:
        """`set poss`: every joint to `positions` (deg) at the reference speeds."""
        self.rpc.call("set", "poss", [float(p) for p in positions])

    def done(self) -> bool:
        return bool(self.rpc.call("get", "dons"))

    def call(self, *words: Any) -> Any:
        """Any other word of the vocabulary (`help` lists them)."""
        return self.rpc.call(*words)
