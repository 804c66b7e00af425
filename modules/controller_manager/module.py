"""The controller_manager module: one control board per part (and Cartesian control per arm).

    python -m modules.controller_manager --backend sim --parts leftArm rightArm
    python -m modules.controller_manager --backend can --interface socketcan --channel leftArm=can3
    python -m modules.controller_manager --backend can --emulate      # emulated iPOS drives in-process
    python -m modules.controller_manager --backend can --interface zenoh --channel leftArm=leftArm   # drives of python -m modules.can_drives
    python -m modules.controller_manager --estop quick-stop           # the estop's reaction (default hold)

`--backend` and each back end's flags come from the back-end registry (`backends/registry.py`);
the flags given are checked against the chosen back end before anything is built, and only
that back end's module (for `can`, with canopen and python-can) is imported.
"""
from __future__ import annotations

import argparse
import contextlib
import os
from pathlib import Path
from typing import Any

from modules.controller_manager.backends import PartContext, add_backend_arguments, backend_from
from modules.controller_manager.cartesian import CartesianControl
from modules.controller_manager.control_board import ESTOP_REACTIONS, ControlBoard
from shared.module import Module
from shared.robot import load_robot


def estop_file(namespace: str | None, prefix: str) -> Path:
    """This host's estop latch for one namespace and prefix, in the user's state folder (XDG)."""
    state = Path(os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state")
    return state / "cgda" / "estop" / f"{namespace or 'default'}-{prefix}.json"


class ControllerManager(Module):
    """TEO's control boards over any registered back end (the simulator `sim`, CAN drives `can`)."""

    name = "controller_manager"
    period = 0.01            # state at 100 Hz

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--robot", default="teo", help="robot file name under robots/ or a path")
        parser.add_argument("--parts", nargs="+", default=["leftArm", "rightArm"], help="parts to serve")
        parser.add_argument("--watchdog", type=float, default=0.1, help="command stream watchdog (s)")
        parser.add_argument("--no-cartesian", action="store_true", help="no CartesianControl servers")
        parser.add_argument("--estop", choices=ESTOP_REACTIONS, default="hold",
                            help="what the boards do when the emergency stop engages (<prefix>/estop): hold "
                                 "where they are, or the back end's quick stop first")
        parser.add_argument("--estop-file", type=Path, default=None,
                            help="where the boards keep the estop state across restarts (default: "
                                 "$XDG_STATE_HOME or ~/.local/state, cgda/estop/<namespace>-<prefix>.json)")
        add_backend_arguments(parser)

    def configure(self, args: argparse.Namespace) -> None:
        entry, parameters = backend_from(args)        # refuses a wrong flag before anything is built
        backend_class = entry.load()
        robot = load_robot(args.robot)
        self._stack = contextlib.ExitStack()
        self.boards: dict[str, ControlBoard] = {}
        latch = args.estop_file or estop_file(self.node.settings.namespace, self.prefix)
        self.cartesian: dict[str, CartesianControl] = {}
        try:
            for name in args.parts:
                part = robot.part(name)
                backend = backend_class.for_part(PartContext(part, self.node, self.prefix, self._stack),
                                                 **parameters)
                board = ControlBoard(self.node, self.prefix, name, backend, watchdog=args.watchdog,
                                     estop_reaction=args.estop, estop_file=latch)
                board.open()
                self._stack.callback(board.close)
                self.boards[name] = board
                if not args.no_cartesian:
                    cart = CartesianControl(self.node, self.prefix, part, board)
                    cart.open()
                    self._stack.callback(cart.close)
                    self.cartesian[name] = cart
        except BaseException:
            self._stack.close()
            raise

    def update(self) -> None:
        for board in self.boards.values():
            board.update()

    def status(self) -> dict[str, Any]:
        return {"parts": {name: board.status() for name, board in self.boards.items()}}

    def interrupt(self) -> None:
        for cart in self.cartesian.values():
            cart.stop()

    def close(self) -> None:
        self._stack.close()
