"""A real module for console tests: a six-joint arm with a control-board-like word vocabulary
(multi-word commands, limits that make commands fail), a state stream and a command stream."""
from __future__ import annotations

from typing import Any

import numpy as np

from shared.bus import RpcError
from shared.contracts.board import JointCommand, JointState
from shared.module import Module

LIMIT = 90.0
MODES = ("pos", "vel", "posd", "torq", "idl")


class ToyArm(Module):
    name = "toy_arm"
    period = 0.02

    def configure(self, args: Any) -> None:
        self.position = np.zeros(6)
        self.modes = ["pos"] * 6
        v = self.vocabulary
        v.add("get encs", lambda: self.position, help="encoder positions (deg)")
        v.add("get enc", lambda j: float(self.position[self._joint(j)]), help="one encoder (deg)", args="j")
        v.add("set pos", self._set_pos, help="move one joint (deg)", args="j v")
        v.add("set poss", self._set_poss, help="move every joint (deg)", args="(…)")
        v.add("get llim", lambda j: [-LIMIT, LIMIT] if self._joint(j) >= 0 else None, help="joint limits",
              args="j")
        v.add("set icmd cmod", self._set_mode, help="control mode of one joint", args="j " + "|".join(MODES))
        v.add("get icmd cmds", lambda: self.modes, help="control modes")
        self.node.serve(self.key("toyArm", "rpc"), v)
        self.state = self.node.publisher(self.key("toyArm", "state"), JointState)
        self.node.subscriber(self.key("toyArm", "command"), JointCommand, on_message=self._command,
                             latched=False)

    def update(self) -> None:
        self.state.put(JointState(names=[f"j{i}" for i in range(6)], position=self.position.copy(),
                                    mode=list(self.modes)))

    def _joint(self, j: Any) -> int:
        if not isinstance(j, int) or not 0 <= j < 6:
            raise RpcError(f"no joint {j!r} (0..5)")
        return j

    def _check(self, values: np.ndarray) -> np.ndarray:
        if not np.all(np.isfinite(values)) or np.any(np.abs(values) > LIMIT):
            raise RpcError(f"{values.tolist()} outside [{-LIMIT:g}, {LIMIT:g}]")
        return values

    def _set_pos(self, j: Any, v: Any) -> None:
        self.position[self._joint(j)] = self._check(np.array([v], dtype=float))[0]

    def _set_poss(self, values: Any) -> None:
        if not isinstance(values, list) or len(values) != 6:
            raise RpcError("set poss needs a list of 6 positions")
        self.position = self._check(np.array(values, dtype=float))

    def _set_mode(self, j: Any, mode: Any) -> None:
        if mode not in MODES:
            raise RpcError(f"unknown mode {mode!r}")
        self.modes[self._joint(j)] = mode

    def _command(self, cmd: JointCommand) -> None:
        if cmd.mode == "pos" and cmd.values.shape == (6,):
            try:
                self.position = self._check(cmd.values.astype(float))
            except RpcError as exc:
                self.log.warning("command dropped: %s", exc)


if __name__ == "__main__":
    raise SystemExit(ToyArm.main())
