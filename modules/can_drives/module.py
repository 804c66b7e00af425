"""Emulated CAN drives: TEO's iPOS drives and CUI absolute encoders of some parts, in a process of
their own, on a CAN bus that crosses processes, so the controller manager is restarted, killed or
faulted against drives that outlive it (as TEO's do) and the arm stays where it is.

    python -m modules.can_drives --parts leftArm rightArm          (zenoh: keys <prefix>/can/<part>)
    cgda console can_drives -c "fault 21 heartbeat" -c "get drive 21" -c "clear 21"

The bus is python-can's `zenoh` interface (shared/can/zenoh_bus.py) on this module's own session,
`<prefix>/can/<channel>` per part (the channel defaults to the part's name); `--interface
udp_multicast` or `socketcan` (a vcan channel) also cross processes. The motors run on the
drives' own thread; this module adds the RPC that injects and clears faults (`fault`, `clear`,
the kinds in `faults`) and shows each drive (`get drive`, `get drives`, `status`).
"""
from __future__ import annotations

import argparse
import logging
from typing import Any

from shared.bus import RpcError
from shared.contracts import keys
from shared.can.emulated import FAULTS, EmulatedDrives, EmulatedIpos
from shared.module import Module
from shared.robot import load_robot


def _pairs(words: list[str], flag: str, example: str) -> dict[str, str]:
    """KEY=VALUE words as a dict; ValueError naming the flag and the word."""
    pairs = {}
    for word in words:
        key, sep, value = word.partition("=")
        if not (key and sep and value):
            raise ValueError(f"{flag} {word!r}: expected KEY=VALUE, e.g. {example}")
        pairs[key] = value
    return pairs


class CanDrives(Module):
    """The emulated drives of `--parts`, one bus per part; RPC to fault them and watch them."""
    name = "can_drives"
    period = 0.5

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--robot", default="teo", help="robot file whose parts' drives are emulated")
        parser.add_argument("--parts", nargs="+", default=["leftArm", "rightArm"], help="parts to emulate")
        parser.add_argument("--interface", default="zenoh",
                            help="python-can interface that crosses processes (zenoh, udp_multicast, socketcan)")
        parser.add_argument("--channel", nargs="*", default=[], metavar="PART=CHANNEL",
                            help="channel per part (default: the part's name; zenoh: key <prefix>/can/<channel>)")
        parser.add_argument("--absolute", nargs="*", default=[], metavar="ID=DEG",
                            help="where a joint is at power-on (deg, what its CUI reports), e.g. 21=30")

    def configure(self, args: argparse.Namespace) -> None:
        if not self.log.isEnabledFor(logging.DEBUG):
            logging.getLogger("canopen").setLevel(logging.WARNING)   # a line per SDO transfer otherwise
        robot = load_robot(args.robot)
        channels = _pairs(args.channel, "--channel", "leftArm=can3")
        absolute = {int(k): float(v) for k, v in _pairs(args.absolute, "--absolute", "21=30").items()}
        if unknown := sorted(set(channels) - set(args.parts)):
            raise ValueError(f"--channel names parts {unknown} that --parts does not emulate")
        self.buses: dict[str, EmulatedDrives] = {}
        self.drives: dict[int, tuple[str, EmulatedDrives]] = {}
        try:
            for part_name in args.parts:
                joints = robot.part(part_name).joints
                ids = [j.drive.can_id for j in joints if j.drive is not None]
                channel, options = channels.get(part_name, part_name), {}
                if args.interface == "zenoh":
                    channel, options = keys.can_bus(self.prefix, channel), {"session": self.node.session}
                bus = EmulatedDrives(ids, interface=args.interface, channel=channel, absolute=absolute,
                                     cui_reverse=[j.drive.can_id for j in joints if j.drive and j.drive.reverse],
                                     robot=args.robot, bus_options=options)
                self.buses[part_name] = bus
                self.drives.update({i: (part_name, bus) for i in ids})
                self.log.info("emulating %s drives %s on %s %s", part_name, ids, args.interface, channel)
        except Exception:
            self.close()
            raise
        v = self.vocabulary
        v.add("fault", self.fault, "inject a lasting fault of KIND (see 'faults') into drive ID", "ID KIND")
        v.add("clear", self.clear, "clear fault KIND of drive ID, or all its faults", "ID [KIND]")
        v.add("faults", lambda: dict(FAULTS), "the fault kinds and what each does", read=True)
        v.add("get drive", self.get_drive, "state, mode, position and faults of drive ID", "ID", read=True)
        v.add("get drives", self.get_drives, "every drive's state, mode, position and faults", read=True)

    def _drive(self, node_id: Any) -> tuple[int, EmulatedDrives, EmulatedIpos]:
        try:
            i = int(node_id)
            return i, self.drives[i][1], self.drives[i][1][i]
        except (TypeError, ValueError, KeyError):
            raise RpcError(f"no emulated drive {node_id!r}; drives: {sorted(self.drives)}") from None

    def fault(self, node_id: Any, kind: str) -> dict[str, Any]:
        i, bus, drive = self._drive(node_id)
        if not isinstance(kind, str) or kind not in FAULTS:
            raise RpcError(f"unknown fault {kind!r}; kinds: {', '.join(FAULTS)}")
        bus.inject(i, kind)
        self.log.warning("drive %d: fault %s injected", i, kind)
        return drive.report()

    def clear(self, node_id: Any, kind: str | None = None) -> dict[str, Any]:
        i, bus, drive = self._drive(node_id)
        if kind is not None and (not isinstance(kind, str) or kind not in FAULTS):
            raise RpcError(f"unknown fault {kind!r}; kinds: {', '.join(FAULTS)}")
        bus.clear(i, kind)
        self.log.info("drive %d: fault %s cleared", i, kind or "(all)")
        return drive.report()

    def get_drive(self, node_id: Any) -> dict[str, Any]:
        return self._drive(node_id)[2].report()

    def get_drives(self) -> dict[str, dict[str, Any]]:
        return {str(i): bus[i].report() for i, (_part, bus) in sorted(self.drives.items())}

    def status(self) -> dict[str, Any]:
        return {"interface": self.args.interface,
                "parts": {part: {"channel": str(bus.network.bus.channel_info), "drives": sorted(bus.drives)}
                          for part, bus in self.buses.items()},
                "faulted": {str(i): sorted(bus[i].faults) for i, (_p, bus) in self.drives.items() if bus[i].faults}}

    def close(self) -> None:
        for bus in self.buses.values():
            bus.close()
