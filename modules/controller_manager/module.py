"""The controller_manager module: one control board per part (and Cartesian control per arm).

    python -m modules.controller_manager --backend sim --parts leftArm rightArm
    python -m modules.controller_manager --backend can --interface socketcan --channel leftArm=can3
    python -m modules.controller_manager --backend can --emulate      # emulated iPOS drives in-process

`--backend` and each back end's flags come from the back-end registry (`backends/registry.py`);
the flags given are checked against the chosen back end before anything is built, and only
that back end's module (for `can`, with canopen and python-can) is imported.
"""
from __future__ import annotations

import argparse
import contextlib
from typing import Any

from modules.controller_manager.backends import PartContext, add_backend_arguments, backend_from
from modules.controller_manager.cartesian import CartesianControl
from modules.controller_manager.control_board import ControlBoard
from shared.module import Module
from shared.robot import load_robot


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
        add_backend_arguments(parser)

    def configure(self, args: argparse.Namespace) -> None:
        entry, parameters = backend_from(args)        # refuses a wrong flag before anything is built
        backend_class = entry.load()
        robot = load_robot(args.robot)
        self._stack = contextlib.ExitStack()
        self.boards: dict[str, ControlBoard] = {}
        self.cartesian: dict[str, CartesianControl] = {}
        try:
            for name in args.parts:
                part = robot.part(name)
                backend = backend_class.for_part(PartContext(part, self.node, self.prefix, self._stack),
                                                 **parameters)
                board = ControlBoard(self.node, self.prefix, name, backend, watchdog=args.watchdog)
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
