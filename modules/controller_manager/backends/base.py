"""The one small interface every hardware back end offers, in joint units (deg, deg/s, N·m).

Like python-can's `BusABC`: the control board talks to `Backend` only, and the registry
(`registry.py`: back ends by name, with their parameters) picks the implementation (`sim`,
`can`), so the same board runs on the simulator and the robot. Each back end builds itself for
one part (`for_part`), wiring what it needs from its parameters; conversion to drive units
lives inside each back end. Every back end refuses (raises) commands outside a joint's limits
or addressed to a faulted joint, so nothing out of range reaches a motor even if a caller
forgets to check.
"""
from __future__ import annotations

import contextlib
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from shared.contracts.board import Mode
from shared.robot.model import Joint, Part

if TYPE_CHECKING:
    from shared.bus import Node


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
        if not np.all(np.isfinite(vals)):
            raise LimitError(f"non-finite value in {vals.tolist()}")
        faulted = self.faults()
        for j in idx:
            if j in faulted:
                raise FaultError(f"joint {j} ({self.joints[j].name}) is faulted: {faulted[j]}")
        self.check_limits(mode, vals, idx)
        self._write(Mode(mode), vals, idx)

    def check_limits(self, mode: Mode, values: np.ndarray, joints: list[int]) -> None:
        """Raise LimitError for a position outside [lower, upper], a speed above max_velocity or a
        torque above max_torque."""
        for v, j in zip(values, joints):
            joint = self.joints[j]
            if mode in (Mode.POS, Mode.POSD) and not joint.within(v):
                raise LimitError(f"joint {j} ({joint.name}): {v:g} deg outside "
                                 f"[{joint.lower:g}, {joint.upper:g}]")
            if mode == Mode.VEL and abs(v) > joint.max_velocity:
                raise LimitError(f"joint {j} ({joint.name}): {v:g} deg/s beyond "
                                 f"±{joint.max_velocity:g}")
            if mode == Mode.TORQ and joint.max_torque > 0 and abs(v) > joint.max_torque:
                raise LimitError(f"joint {j} ({joint.name}): {v:g} N·m beyond ±{joint.max_torque:g}")

    def __enter__(self) -> Backend:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

