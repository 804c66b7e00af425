"""Joint monitor, the module to copy when writing one: it subscribes to a control board's state,
publishes a derived message on its own key and serves one RPC word.

    python -m modules.joint_monitor --part leftArm --connect tcp/127.0.0.1:7447
    cgda echo teoSim/leftArm/speed          cgda console joint_monitor -c peak

Each `<prefix>/<part>/state` sample becomes a `cgda.JointSpeed` on `<prefix>/<part>/speed`: every
joint's |velocity| and the highest seen since the start, so a too-fast trajectory shows after the
fact. `peak` answers that highest speed per joint over RPC.
"""
from __future__ import annotations

import argparse
from typing import Annotated, Any

import msgspec
import numpy as np

from shared.bus import RpcError, message
from shared.bus.codec import unit
from shared.contracts import keys
from shared.contracts.board import JointState
from shared.module import Module


@message("cgda.JointSpeed", 1)
class JointSpeed(msgspec.Struct, kw_only=True):
    """A part's joint speeds at one instant, and the highest each has reached."""
    names: list[str]
    speed: Annotated[np.ndarray, unit("deg/s", "|velocity| of each joint")]
    peak: Annotated[np.ndarray, unit("deg/s", "highest speed since the start (or the joints changed)")]
    stamp: Annotated[float, unit("s", "the stamp of the state it comes from")] = 0.0


class JointMonitor(Module):
    """Publishes the speed of a part's joints on `<prefix>/<part>/speed` and answers `peak`."""
    name = "joint_monitor"

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--part", default="leftArm", help="the control board to watch")

    def configure(self, args: argparse.Namespace) -> None:
        self.state_key = keys.part_state(self.prefix, args.part)
        self.last: JointSpeed | None = None    # replaced whole, never mutated: RPC reads it safely
        self.speeds = self.node.publisher(keys.part_speed(self.prefix, args.part), JointSpeed)
        self.states = self.node.subscriber(self.state_key, JointState, on_message=self.on_state)
        self.vocabulary.add("peak", self.peak, help="highest speed of each joint so far (deg/s)",
                            read=True)

    def on_state(self, state: JointState) -> None:
        """Runs on the subscriber's Zenoh thread for every state sample: quick, never blocking."""
        speed = np.abs(state.velocity)
        last = self.last
        peak = np.maximum(last.peak, speed) if last is not None and last.names == state.names else speed
        self.last = JointSpeed(names=state.names, speed=speed, peak=peak, stamp=state.stamp)
        self.speeds.put(self.last)

    def peak(self) -> dict[str, float]:
        """Runs on this module's RPC worker thread; an RpcError is a `[fail]` reply."""
        if (last := self.last) is None:
            raise RpcError(f"no state on {self.state_key} yet")
        return dict(zip(last.names, last.peak.tolist()))

    def status(self) -> dict[str, Any]:
        return {"part": self.args.part, "states": self.states.received}
