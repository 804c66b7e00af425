"""The one small interface every hardware back end offers, in joint units (deg, deg/s, N·m).

Like python-can's `BusABC`: the control board talks to `Backend` only, and the registry
(`registry.py`: back ends by name, with their parameters) picks the implementation (`sim`,
`can`), so the same board runs on the simulator and the robot. Each back end builds itself for
one part (`for_part`), wiring what it needs from its parameters; conversion to drive units
lives inside each back end. Every back end refuses (raises) commands outside a joint's limits
or addressed to a faulted joint, so nothing out of range reaches a motor even if a caller
forgets to check.

`check_limits` is the one check of every reference and profile setting (positions, velocities,
torques, reference speeds and accelerations): the control board runs it on every path (RPC, the
command stream, Cartesian motions, controllers' torques) before a value reaches its state, and
`write` runs it again before anything reaches the hardware. Non-finite or out-of-range values
are refused with the joint and the value named, never clamped.
"""
from __future__ import annotations

import contextlib
import enum
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from shared.contracts.board import Mode
from shared.robot.model import Joint, Part

if TYPE_CHECKING:
    from shared.bus import Node


ACCELERATION_BOUND = 20.0
"""1/s: a joint's reference acceleration may be at most this many times its max velocity, i.e.
from rest to top speed in 50 ms (1000 deg/s² on TEO's 50 deg/s joints). The robot file gives no
acceleration limit (TEO's drive defaults only set `refAcceleration 10`), so this documented bound
keeps a typo such as `set acc 0 1e12` from reaching a drive's profile."""


class Setting(enum.StrEnum):
    """The profile settings of `pos` moves, checked like references."""
    SPEED = "ref speed"                 # deg/s, in (0, max_velocity]
    ACCELERATION = "ref acceleration"   # deg/s², in (0, ACCELERATION_BOUND · max_velocity]


_UNITS = {Mode.POS: "deg", Mode.POSD: "deg", Mode.VEL: "deg/s", Mode.TORQ: "N·m", Setting.SPEED: "deg/s",
          Setting.ACCELERATION: "deg/s²"}


class BackendError(RuntimeError):
    """A command the hardware cannot or must not execute; the message names joint and reason."""


class LimitError(BackendError):
    """A value outside a joint's position or velocity limits (refused, never clamped)."""


class FaultError(BackendError):
    """A command addressed to a faulted joint (drive fault, lost heartbeat)."""


@dataclass
class JointReading:
    """One snapshot of a part: positions (deg), velocities (deg/s), torques (N·m), modes, time (s)."""
    position: np.ndarray
    velocity: np.ndarray
    torque: np.ndarray
    modes: list[Mode]
    stamp: float
    faults: dict[int, str] = field(default_factory=dict)
    stale: dict[int, str] = field(default_factory=dict)   # joints whose values are not current, and why


@dataclass(frozen=True)
class PartContext:
    """What the controller manager offers a back end building itself for one part: the part, its
    bus node and key prefix, and an exit stack for what must run beside the back end (emulated
    drives), closed after the part's board."""
    part: Part
    node: Node
    prefix: str
    resources: contextlib.ExitStack


class Backend(ABC):
    """Hardware of one part (e.g. leftArm). Open once, then read/write from one control thread."""

    kind: str = ""

    def __init__(self, joints: Sequence[Joint]) -> None:
        if not joints:
            raise ValueError("a back end needs at least one joint")
        self.joints = tuple(joints)
        self.lower = np.array([j.lower for j in self.joints], dtype=float)
        self.upper = np.array([j.upper for j in self.joints], dtype=float)
        self.max_velocity = np.array([j.max_velocity for j in self.joints], dtype=float)
        self.max_acceleration = ACCELERATION_BOUND * self.max_velocity

    @classmethod
    @abstractmethod
    def for_part(cls, context: PartContext, **parameters: Any) -> Backend:
        """This back end for `context.part`; `parameters` are its registry entry's, validated."""

    @property
    def dof(self) -> int:
        return len(self.joints)

    @abstractmethod
    def open(self) -> None:
        """Connect and bring the hardware to a commandable state (raises BackendError)."""

    @abstractmethod
    def read(self) -> JointReading:
        """Latest state of every joint."""

    @abstractmethod
    def set_mode(self, j: int, mode: Mode) -> None:
        """Switch joint `j` to `mode`."""

    @abstractmethod
    def _write(self, mode: Mode, values: np.ndarray, joints: list[int]) -> None:
        """Send already validated references (joint units) for `joints` in `mode`."""

    @abstractmethod
    def set_ref_speed(self, j: int, speed: float) -> None:
        """Profile speed (deg/s) for `pos` moves of joint `j`."""

    @abstractmethod
    def set_ref_acceleration(self, j: int, acceleration: float) -> None:
        """Profile acceleration (deg/s²) for `pos` moves of joint `j`."""

    def update(self) -> None:
        """Called every control period; back ends that generate motion themselves do it here."""

    def quick_stop(self, joints: list[int]) -> None:
        """Stop `joints` as fast as the hardware can (CiA 402 quick stop on drives). By default
        nothing: the board holds the joints itself right after, which is the stop a back end
        without a quick-stop function gets."""

    @abstractmethod
    def faults(self) -> dict[int, str]:
        """Faulted joints and why; commands to them are refused until cleared."""

    def status(self) -> dict[str, Any]:
        """What the hardware reports beyond joint readings (drive identities, registers…)."""
        return {}

    @abstractmethod
    def close(self) -> None:
        """Leave the hardware safe (drives disabled / idle) and release it."""

    def write(self, mode: Mode, values: Sequence[float] | np.ndarray,
              joints: Sequence[int] | None = None) -> None:
        """Validate and send references: positions in deg, velocities in deg/s, torques in N·m."""
        idx = list(range(self.dof)) if joints is None else [int(j) for j in joints]
        vals = np.asarray(values, dtype=float).reshape(-1)
        if len(vals) != len(idx):
            raise BackendError(f"{len(vals)} values for {len(idx)} joints")
        for j in idx:
            if not 0 <= j < self.dof:
                raise BackendError(f"joint {j} out of range 0..{self.dof - 1}")
        self.check_limits(Mode(mode), vals, idx)
        faulted = self.faults()
        for j in idx:
            if j in faulted:
                raise FaultError(f"joint {j} ({self.joints[j].name}) is faulted: {faulted[j]}")
        self._write(Mode(mode), vals, idx)

    def check_limits(self, what: Mode | Setting, values: Sequence[float] | np.ndarray, joints: list[int]) -> None:
        """Raise LimitError, naming joint and value, for a non-finite value, a position outside
        [lower, upper], a velocity or reference speed above max_velocity, a torque above
        max_torque, or a reference speed or acceleration that is not positive or beyond its bound."""
        for v, j in zip(np.asarray(values, dtype=float).reshape(-1), joints):
            joint = self.joints[j]
            name = f"joint {j} ({joint.name}): {what.value}"
            if not np.isfinite(v):
                raise LimitError(f"{name} {v} is not a finite number")
            if what in (Mode.POS, Mode.POSD) and not joint.within(v):
                raise LimitError(f"{name} {v:g} deg outside [{joint.lower:g}, {joint.upper:g}]")
            if what == Mode.VEL and abs(v) > joint.max_velocity:
                raise LimitError(f"{name} {v:g} deg/s beyond ±{joint.max_velocity:g}")
            if what == Mode.TORQ and joint.max_torque > 0 and abs(v) > joint.max_torque:
                raise LimitError(f"{name} {v:g} N·m beyond ±{joint.max_torque:g}")
            if what in (Setting.SPEED, Setting.ACCELERATION):
                bound = joint.max_velocity if what == Setting.SPEED else self.max_acceleration[j]
                if not 0 < v <= bound:
                    raise LimitError(f"{name} {v:g} {_UNITS[what]} outside (0, {bound:g}]")

    def __enter__(self) -> Backend:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

