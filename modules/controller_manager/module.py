"""The controller_manager module: one control board per part (and Cartesian control per arm).

    python -m modules.controller_manager --backend sim --parts leftArm rightArm
    python -m modules.controller_manager --backend can --interface socketcan --channel leftArm=can3
    python -m modules.controller_manager --backend can --emulate      # emulated iPOS drives in-process

`--emulate` starts emulated iPOS drives for every part on virtual CAN channels inside this
process, for demos without hardware (python-can's virtual bus does not cross processes).
"""
from __future__ import annotations

import argparse
import contextlib
import logging
from typing import Any

from modules.controller_manager.backends import make_backend
from modules.controller_manager.cartesian import CartesianControl
from modules.controller_manager.control_board import ControlBoard
from modules.controller_manager.emulated_drive import EmulatedDrives
from shared.module import Module
from shared.robot import load_robot


def _channels(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        part, sep, channel = item.partition("=")
        if not sep or not part or not channel:
            raise ValueError(f"--channel takes PART=CHANNEL (e.g. leftArm=can3), got {item!r}")
        out[part] = channel
    return out


class ControllerManager(Module):
    """TEO's control boards over the simulator (`sim`) or CAN drives (`can`)."""

    name = "controller_manager"
    period = 0.01            # state at 100 Hz

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--robot", default="teo", help="robot file name under robots/ or a path")
        parser.add_argument("--parts", nargs="+", default=["leftArm", "rightArm"], help="parts to serve")
        parser.add_argument("--backend", choices=["sim", "can"], default="sim")
        parser.add_argument("--hw-prefix", default=None,
                            help="prefix of the simulator's hardware keys (default: --prefix)")
        parser.add_argument("--interface", default="socketcan", help="python-can interface for --backend can")
        parser.add_argument("--channel", nargs="*", default=[], metavar="PART=CHANNEL",
                            help="CAN channel per part (TEO: leftArm=can3 rightArm=can2)")
        parser.add_argument("--sync-period", type=float, default=0.02, help="CAN SYNC period (s)")
        parser.add_argument("--emulate", action="store_true", help="emulated iPOS drives on virtual CAN")
        parser.add_argument("--watchdog", type=float, default=0.1, help="command stream watchdog (s)")
        parser.add_argument("--no-cartesian", action="store_true", help="no CartesianControl servers")

    def configure(self, args: argparse.Namespace) -> None:
        if not self.log.isEnabledFor(logging.DEBUG):
            logging.getLogger("canopen").setLevel(logging.WARNING)   # one INFO line per NMT/PDO step
        robot = load_robot(args.robot)
        channels = _channels(args.channel)
        self._stack = contextlib.ExitStack()
        self.boards: dict[str, ControlBoard] = {}
        self.cartesian: dict[str, CartesianControl] = {}
        try:
            for name in args.parts:
                part = robot.part(name)
                if args.backend == "sim":
                    backend = make_backend("sim", part.joints, node=self.node, part=name,
                                           prefix=args.hw_prefix or self.prefix)
                else:
                    interface, channel = args.interface, channels.get(name)
                    if args.emulate:
                        interface, channel = "virtual", f"{self.prefix}-{name}-{id(self)}"
                        self._stack.enter_context(EmulatedDrives([j.drive.can_id for j in part.joints],
                                                                 channel=channel))
                    if channel is None:
                        raise ValueError(f"no CAN channel for part {name}; give --channel {name}=can3")
                    backend = make_backend("can", part.joints, interface=interface, channel=channel,
                                           sync_period=args.sync_period)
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
