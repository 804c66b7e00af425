"""The Cartesian server, after TEO's ICartesianControl (roboticslab-kinematics-dynamics): its
state vocabs, frames and a thin typed client of `<prefix>/<part>/CartesianControl/rpc`.

Poses are `[x y z rx ry rz]`: metres and a scaled axis-angle in radians, root frame, of the tool
point.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from shared.contracts import keys

if TYPE_CHECKING:
    from shared.bus.node import Node

IDLE, MOVJ, MOVL, MOVV = "ccnc", "ccjc", "cclc", "ccvc"
"""Controller states as `stat` reports them: idle, joint move, linear move, velocity move."""
FRAMES = ("cpfb", "cpft")
"""Reference frames of `movv` (parameter `cpf`): base, tool."""


class CartesianClient:
    """An arm's Cartesian server from another process."""

    def __init__(self, node: Node, prefix: str, part: str, timeout: float = 5.0) -> None:
        self.rpc = node.client(keys.cartesian_rpc(prefix, part), timeout=timeout)

    def stat(self) -> tuple[str, np.ndarray]:
        """The controller's state vocab and the tool pose."""
        state, *pose = self.rpc.call("stat")
        return str(state), np.asarray(pose[:6], float)

    def inv(self, pose: Sequence[float]) -> np.ndarray:
        """Joint values (deg) that reach `pose`; nothing moves."""
        return np.asarray(self.rpc.call("inv", *map(float, pose)), float)

    def movj(self, pose: Sequence[float]) -> None:
        self.rpc.call("movj", *map(float, pose))

    def wait(self, timeout: float = 0.0) -> None:
        """Until the motion ends (0: no limit); the reply comes only then, so the call waits too."""
        self.rpc.call("wait", timeout)
