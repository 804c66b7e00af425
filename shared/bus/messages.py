"""The messages every module shares. A module may add its own with `@message` in its package."""
from __future__ import annotations

from typing import Any

import msgspec
import numpy as np

from shared.bus.codec import message

_EMPTY = np.zeros(0)


@message("cgda.JointState", 1)
class JointState(msgspec.Struct, kw_only=True):
    """A part's joints: positions (deg), velocities (deg/s), torques (N·m), control modes."""
    names: list[str]
    position: np.ndarray
    velocity: np.ndarray = msgspec.field(default_factory=lambda: _EMPTY)
    torque: np.ndarray = msgspec.field(default_factory=lambda: _EMPTY)
    mode: list[str] = msgspec.field(default_factory=list)
    stamp: float = 0.0


@message("cgda.JointCommand", 1)
class JointCommand(msgspec.Struct, kw_only=True):
    """References for some joints (all when `joints` is None) in one mode: pos|vel|posd|torq|idl."""
    mode: str
    values: np.ndarray
    joints: list[int] | None = None
    stamp: float = 0.0


@message("cgda.Features", 1)
class Features(msgspec.Struct, kw_only=True):
    """Named features of one tracked object at one instant; `valid` False means not seen."""
    object: str
    names: list[str]
    values: np.ndarray
    units: list[str] = msgspec.field(default_factory=list)
    valid: bool = True
    stamp: float = 0.0


@message("cgda.Image", 1)
class Image(msgspec.Struct, kw_only=True):
    """A camera frame: `rgb8` (H×W×3 uint8) or `mono16` depth in mm (H×W uint16)."""
    width: int
    height: int
    encoding: str
    data: np.ndarray
    stamp: float = 0.0
    frame: str = ""


@message("cgda.RpcRequest", 1)
class RpcRequest(msgspec.Struct):
    """A word command as YARP's `yarp rpc` sends it: ["set", "pos", 0, 10.0]."""
    words: list[Any]


@message("cgda.RpcReply", 1)
class RpcReply(msgspec.Struct, kw_only=True):
    ok: bool
    value: Any = None
    error: str = ""


@message("cgda.Event", 1)
class Event(msgspec.Struct, kw_only=True):
    """Something worth a log line on the bus: a module started, a restart, a fault."""
    kind: str
    source: str
    text: str = ""
    data: dict[str, Any] = msgspec.field(default_factory=dict)
    stamp: float = 0.0
