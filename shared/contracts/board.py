"""The control board, after YARP's IControlMode / IPositionControl / IEncoders headers: modes, the
joint state and command schemas, whole timed trajectories, the hardware keys' subset of modes,
and a thin typed client.

Served by the controller manager on `<prefix>/<part>/state|command|rpc|trajectory`; the hardware
under it (the simulator, or CAN drives) speaks the same schemas on `<prefix>/hw/<part>/state|setpoint`
with the modes in `HW_MODES`.
"""
from __future__ import annotations

import enum
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Sequence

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


class TrajectoryProgress(msgspec.Struct, kw_only=True):
    """Where the trajectory the board is executing is, carried on the part's state while it runs."""
    id: str                                  # the request's `id`
    point: int                               # the last point whose time has passed, -1 before the first
    points: int
    joints: list[int]
    elapsed: Annotated[float, unit("s", "the trajectory's own time: it stands still while the arm cannot "
                                        "follow (stale or faulted hardware, a joint lagging)")]
    started: Annotated[float, unit("s", "wall clock of the start (its time 0)")]


@message("cgda.JointState", 1)
class JointState(msgspec.Struct, kw_only=True):
    """A part's joints at one instant: positions, velocities, torques, modes and trajectory progress.

    `trajectory` is nil when none runs (readers of the fields before it need not know it)."""
    names: list[str]
    position: Annotated[np.ndarray, unit("deg")]
    velocity: Annotated[np.ndarray, unit("deg/s")] = msgspec.field(default_factory=lambda: _EMPTY)
    torque: Annotated[np.ndarray, unit("N·m")] = msgspec.field(default_factory=lambda: _EMPTY)
    mode: list[Mode] = msgspec.field(default_factory=list)
    stamp: Annotated[float, unit("s", "wall clock, since the epoch")] = 0.0
    trajectory: TrajectoryProgress | None = None


@message("cgda.JointCommand", 1)
class JointCommand(msgspec.Struct, kw_only=True):
    """References for some joints (all when `joints` is None) in one mode."""
    mode: Mode
    values: Annotated[np.ndarray, unit("deg | deg/s | N·m", "as the mode says")]
    joints: list[int] | None = None
    stamp: Annotated[float, unit("s")] = 0.0


MAX_TRAJECTORY_POINTS = 10_000
"""The most points one JointTrajectory may hold (≈ 1 MB for 6 joints with velocities): bounds what
one request costs the board to check and keep."""


@message("cgda.JointTrajectory", 1)
class JointTrajectory(msgspec.Struct, kw_only=True):
    """A whole timed trajectory for some joints (all when `joints` is None), run by the board's loop.

    From where the joints are at the request, through `positions[i]` at `times[i]`: linear in
    joint space between points, or cubic Hermite when `velocities` are given (the start taken at
    rest). A first point at time 0 must be where the joints are."""
    max_bytes: ClassVar[int] = MAX_TRAJECTORY_POINTS * (1 + 2 * 7) * 8 + 64 * 1024
    """The largest request the board decodes: the most points for 7 joints with positions and
    velocities (float64), and 64 kB for the rest."""

    times: Annotated[np.ndarray, unit("s", "(P,) since the start, strictly increasing, first ≥ 0")]
    positions: Annotated[np.ndarray, unit("deg", "(P, J), J = len(joints) or the part's joints")]
    velocities: Annotated[np.ndarray | None, unit("deg/s", "(P, J); nil: linear between points")] = None
    joints: list[int] | None = None
    id: str = ""                             # echoed in the progress and the result
    stamp: Annotated[float, unit("s")] = 0.0

    def validate(self, where: str = "trajectory", dof: int | None = None) -> None:
        """Raises ValueError naming the field and point when shapes, times or numbers are wrong;
        `dof` is the part's joint count when known (the board knows it; a client may not)."""
        times = np.asarray(self.times)
        if times.ndim != 1 or not 1 <= len(times) <= MAX_TRAJECTORY_POINTS:
            raise ValueError(f"{where}: times must be 1 to {MAX_TRAJECTORY_POINTS} numbers, got shape {times.shape}")
        if self.joints is not None and not self.joints:
            raise ValueError(f"{where}: joints is an empty list; give the joints to move, or none for all")
        width = len(self.joints) if self.joints is not None else dof
        for name in ("positions", "velocities"):
            values = getattr(self, name)
            if values is None:
                continue
            shape = np.shape(values)
            if len(shape) != 2 or shape[0] != len(times) or shape[1] != (width or shape[1]) or not shape[1]:
                raise ValueError(f"{where}: {name} has shape {shape}, expected ({len(times)}, {width or 'J'})")
            width = shape[1]
            bad = np.argwhere(~np.isfinite(np.asarray(values, float)))
            if bad.size:
                raise ValueError(f"{where}: {name}[{bad[0][0]}] joint {bad[0][1]} is not a finite number")
        if (bad := np.flatnonzero(~np.isfinite(times))).size:
            raise ValueError(f"{where}: times[{bad[0]}] is not a finite number")
        if times[0] < 0:
            raise ValueError(f"{where}: times[0] is {times[0]:g} s; the first point cannot come before the start")
        if (back := np.flatnonzero(np.diff(times) <= 0)).size:
            i = int(back[0]) + 1
            raise ValueError(f"{where}: times must increase strictly: point {i} at {times[i]:g} s "
                             f"after point {i - 1} at {times[i - 1]:g} s")


class TrajectoryStatus(enum.StrEnum):
    """How a trajectory request ended."""
    COMPLETED = "completed"    # every point passed; the joints hold the last one
    STOPPED = "stopped"        # ended early (stop, another command, a fault); the joints hold where they were
    REFUSED = "refused"        # checked before starting and not started: nothing moved


@message("cgda.TrajectoryResult", 1)
class TrajectoryResult(msgspec.Struct, kw_only=True):
    """The board's answer to a JointTrajectory, sent when it has ended (or been refused)."""
    status: TrajectoryStatus
    reason: str = ""                         # why it stopped or was refused, naming point and joint
    point: int = -1                          # the last point reached, -1: none
    position: Annotated[np.ndarray, unit("deg", "every joint of the part at the end")] = \
        msgspec.field(default_factory=lambda: _EMPTY)
    started: Annotated[float, unit("s", "wall clock of the start (its time 0); 0 when refused")] = 0.0
    duration: Annotated[float, unit("s", "from the start to the end")] = 0.0
    id: str = ""

    @property
    def completed(self) -> bool:
        return self.status == TrajectoryStatus.COMPLETED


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

    def execute(self, trajectory: JointTrajectory, timeout: float | None = None) -> TrajectoryResult:
        """Runs `trajectory` on the board and waits for its end (by default its duration + 10 s);
        raises ValueError before sending a malformed one, RpcError when no board answers."""
        trajectory.validate(keys.part_trajectory(self.prefix, self.part))
        if timeout is None:
            timeout = float(np.ceil(trajectory.times[-1])) + 10.0     # whole seconds: one querier per length
        return self.node.request(keys.part_trajectory(self.prefix, self.part), trajectory, TrajectoryResult,
                                 timeout=timeout)

    def call(self, *words: Any) -> Any:
        """Any other word of the vocabulary (`help` lists them)."""
        return self.rpc.call(*words)
