"""Emulated Technosoft iPOS drives on a python-can bus, for tests and demos without hardware.

Each `EmulatedIpos` is a canopen `LocalNode` serving `ipos.object_dictionary` (SDO server, NMT
slave, heartbeat producer from 0x1017) plus what a real drive adds: the CiA 402 state machine on
the controlword, a PDO engine (RPDOs written into the dictionary, TPDOs with transmission type
1..240 sent on every SYNC, event-driven ones (254/255) when their payload changes and again after
their event timer; inhibit times are not enforced) and a motor model: in profile position
the shaft follows a trapezoidal profile (0x6081/0x6083), in profile velocity it ramps to 0x60FF,
in CSP it follows 0x607A limited by 0x6080, in external torque the current follows 0x201C and the
shaft stands still. Software limits 0x607D bound every motion. Faults can be injected
(`inject_fault` sets FAULT and the motion error register 0x2000, `stop_heartbeat`) to exercise the
master's monitoring; a fault reset (controlword bit 7) clears them.

Beside each iPOS runs an `EmulatedCui`, TEO's absolute encoder on the joint (id + 100), reporting
a configurable joint position, so a start-up can begin away from zero; the iPOS's own relative
encoder powers up at 0 and only the master's copy (0x2081) makes the two agree.

Run N drives in one process: `python -m modules.controller_manager.emulated_drive --channel X
--ids 21 22 23 --absolute 21=30 23=-20` (`--interface virtual` only reaches buses in the same
process; use `udp_multicast` or a SocketCAN `vcan` channel to reach another process).
"""
from __future__ import annotations

import argparse
import logging
import signal
import struct
import threading
import time
from collections.abc import Collection, Mapping, Sequence

import canopen
import numpy as np
from canopen.profiles.p402 import State402

from shared.can import ipos
from shared.robot.profile import trapezoid_step

log = logging.getLogger(__name__)

STATE_BITS = {state: bits for state, (_mask, bits) in State402.SW_MASK.items()}
SW_VOLTAGE_ENABLED, SW_REMOTE, SW_TARGET_REACHED, SW_SETPOINT_ACK = 0x10, 0x200, 0x400, 0x1000
NMT_RESET_COMMANDS = (0x81, 0x82)
SYNC_COB_ID = 0x80


def next_state(state: str, controlword: int) -> str:
    """CiA 402 device control: the state a controlword leads to from `state`."""
    if state == "FAULT":
        return state      # leaving FAULT needs a rising edge of bit 7, handled by the caller
    if controlword & 0x82 == 0x00:                                   # disable voltage
        return "SWITCH ON DISABLED"
    if controlword & 0x86 == 0x02:                                   # quick stop
        return "QUICK STOP ACTIVE" if state == "OPERATION ENABLED" else (
            state if state == "QUICK STOP ACTIVE" else "SWITCH ON DISABLED")
    if controlword & 0x87 == 0x06:                                   # shutdown
        return "READY TO SWITCH ON" if state in (
            "SWITCH ON DISABLED", "SWITCHED ON", "OPERATION ENABLED") else state
    if controlword & 0x8F == 0x07:                                   # switch on / disable operation
        return "SWITCHED ON" if state in ("READY TO SWITCH ON", "OPERATION ENABLED") else state
    if controlword & 0x8F == 0x0F:                                   # enable operation
        if state in ("SWITCHED ON", "QUICK STOP ACTIVE"):
            return "OPERATION ENABLED"
        return "SWITCHED ON" if state == "READY TO SWITCH ON" else state
    return state


class EmulatedIpos:
    """One emulated iPOS drive attached to a canopen `Network`."""

    def __init__(self, network: canopen.Network, node_id: int, position: int = 0) -> None:
        self.id = node_id
        self.network = network
        self.node = canopen.LocalNode(node_id, ipos.object_dictionary(node_id))
        network.add_node(self.node)
        self._lock = threading.RLock()
        self.state = "SWITCH ON DISABLED"
        self.position = float(position)      # counts
        self.velocity = 0.0                  # counts/s
        self.current = 0                     # drive current units
        self.mer = self.der = 0              # motion / detailed error registers (0x2000 / 0x2002)
        self.pp_target = float(position)     # accepted profile-position target (counts)
        self._controlword = 0
        self._mode = 0
        self._last = time.monotonic()
        self._sent: dict[int, tuple[bytes, float]] = {}    # event TPDO n -> (payload, time sent)
        self.node.add_read_callback(self._on_read)
        self.node.add_write_callback(self._on_write)
        network.subscribe(SYNC_COB_ID, self._on_sync)
        network.subscribe(0, self._on_nmt)
        for n in range(4):
            network.subscribe(0x200 + 0x100 * n + node_id, self._on_rpdo)

    # -- dictionary access (stored values, without the live-value read callback) ---------------
    def _var(self, index: int, sub: int) -> canopen.objectdictionary.ODVariable:
        obj = self.node.object_dictionary[index]
        return obj if isinstance(obj, canopen.objectdictionary.ODVariable) else obj[sub]

    def _get(self, index: int, sub: int = 0) -> int:
        raw = self.node.data_store.get(index, {}).get(sub)
        var = self._var(index, sub)
        return int(var.decode_raw(raw) if raw is not None else var.default)

    def _set(self, index: int, value: int, sub: int = 0) -> None:
        self.node.data_store.setdefault(index, {})[sub] = self._var(index, sub).encode_raw(value)

    @property
    def mode(self) -> int:
        """Mode of operation in force (0x6061)."""
        return self._mode

    @property
    def statusword(self) -> int:
        word = STATE_BITS[self.state] | SW_REMOTE
        if self.state in ("READY TO SWITCH ON", "SWITCHED ON", "OPERATION ENABLED", "QUICK STOP ACTIVE"):
            word |= SW_VOLTAGE_ENABLED
        if abs(self.pp_target - self.position) < 0.5 and abs(self.velocity) < 1e-9:
            word |= SW_TARGET_REACHED
        if self._controlword & ipos.CW_NEW_SETPOINT and self.mode == ipos.OPMODE["pos"]:
            word |= SW_SETPOINT_ACK
        return word

    @property
    def msr(self) -> int:
        """Manufacturer status register (high word of 0x1002): bit 0 set-up done, bit 15 fault."""
        return 0x0001 | (0x8000 if self.state == "FAULT" else 0)

    def _on_read(self, index: int, subindex: int, od: object) -> int | None:
        with self._lock:
            self._advance()
            live = {ipos.STATUSWORD: self.statusword, ipos.MODES_DISPLAY: self._mode,
                    ipos.MODES_OF_OPERATION: self._mode,
                    ipos.POSITION_INTERNAL: int(round(self.position)),
                    ipos.POSITION_ACTUAL: int(round(self.position)),
                    ipos.VELOCITY_ACTUAL: int(round(self.velocity * ipos.SAMPLING_PERIOD * ipos.FIXED_16_16)),
                    ipos.TORQUE_ACTUAL: self.current,
                    ipos.MANUFACTURER_STATUS: self.msr << 16 | self.statusword,
                    ipos.MOTION_ERROR: self.mer, ipos.DETAILED_ERROR: self.der}
            return live.get(index)

    def _on_write(self, index: int, subindex: int, od: canopen.objectdictionary.ODVariable,
                  data: bytes) -> None:
        value = od.decode_raw(data)
        with self._lock:
            self._advance()
            if index == ipos.CONTROLWORD:
                self._on_controlword(int(value))
            elif index == ipos.SET_ACTUAL_POSITION:
                self.position = self.pp_target = float(value)
            elif index == ipos.MODES_OF_OPERATION:
                self._mode = int(value)
                self.pp_target, self.velocity = self.position, 0.0
                self._set(ipos.TARGET_POSITION, int(round(self.position)))
        if index in (ipos.CONTROLWORD, ipos.MODES_OF_OPERATION):
            self._send_event_tpdos()

    def _on_controlword(self, word: int) -> None:
        rising = word & ~self._controlword
        if self.state == "FAULT" and rising & ipos.CW_FAULT_RESET:
            self.state = "SWITCH ON DISABLED"
            self.mer = self.der = 0
        else:
            self.state = next_state(self.state, word)
        if (self.state == "OPERATION ENABLED" and self.mode == ipos.OPMODE["pos"]
                and rising & ipos.CW_NEW_SETPOINT):
            self.pp_target = float(self._clamp(self._get(ipos.TARGET_POSITION)))
        self._controlword = word

    # -- motor model ---------------------------------------------------------------------------
    def _clamp(self, counts: float) -> float:
        return min(max(counts, self._get(ipos.SOFTWARE_LIMITS, 1)), self._get(ipos.SOFTWARE_LIMITS, 2))

    def _advance(self) -> None:
        now = time.monotonic()
        dt, self._last = min(now - self._last, 0.1), now
        mode = self.mode
        if self.state != "OPERATION ENABLED" or mode == ipos.OPMODE["idl"]:
            self.velocity, self.current = 0.0, 0
            return
        per_s = 1.0 / (ipos.SAMPLING_PERIOD * ipos.FIXED_16_16)
        accel = self._get(ipos.PROFILE_ACCELERATION) * per_s / ipos.SAMPLING_PERIOD
        vmax = self._get(ipos.MAX_SPEED) * per_s
        self.current = 0
        if mode == ipos.OPMODE["pos"]:
            speed = min(self._get(ipos.PROFILE_VELOCITY) * per_s, vmax)
            pos, vel = trapezoid_step(np.array([self.position]), np.array([self.velocity]),
                                      np.array([self.pp_target]), np.array([speed]), np.array([accel]), dt)
            self.position, self.velocity = float(pos[0]), float(vel[0])
        elif mode == ipos.OPMODE["vel"]:
            wanted = float(np.clip(self._get(ipos.TARGET_VELOCITY) * per_s, -vmax, vmax))
            self.velocity += float(np.clip(wanted - self.velocity, -accel * dt, accel * dt))
            self.position += self.velocity * dt
        elif mode == ipos.OPMODE["posd"]:
            step = float(np.clip(self._clamp(self._get(ipos.TARGET_POSITION)) - self.position,
                                 -vmax * dt, vmax * dt))
            self.position += step
            self.velocity = step / dt if dt > 0 else 0.0
        elif mode == ipos.OPMODE["torq"]:
            self.velocity, self.current = 0.0, int(np.clip(self._get(ipos.EXTERNAL_REFERENCE), -32768, 32767))
        clamped = self._clamp(self.position)
        if clamped != self.position:
            self.position, self.velocity = clamped, 0.0

    # -- PDO engine ----------------------------------------------------------------------------
    def _on_rpdo(self, can_id: int, data: bytearray, timestamp: float) -> None:
        n = (can_id - self.id) // 0x100 - 2
        cob = self._get(0x1400 + n, 1)
        if cob & (1 << 31) or cob & 0x7FF != can_id:
            return
        entries = [self._get(0x1600 + n, k) for k in range(1, self._get(0x1600 + n, 0) + 1)]
        if sum(e & 0xFF for e in entries) != 8 * len(data):
            log.warning("drive %d: RPDO%d with %d bytes does not match its mapping; ignored", self.id, n + 1, len(data))
            return
        offset = 0
        for entry in entries:
            size = (entry & 0xFF) // 8
            self.node.set_data(entry >> 16, (entry >> 8) & 0xFF, bytes(data[offset:offset + size]))
            offset += size
        self._send_event_tpdos()

    def _tpdo_payload(self, n: int) -> tuple[int, bytes] | None:
        cob = self._get(0x1800 + n, 1)
        if cob & (1 << 31):
            return None
        payload = b"".join(self.node.get_data(e >> 16, (e >> 8) & 0xFF) for e in
                           (self._get(0x1A00 + n, k) for k in range(1, self._get(0x1A00 + n, 0) + 1)))
        return cob & 0x7FF, payload

    def _on_sync(self, can_id: int, data: bytearray, timestamp: float) -> None:
        """Synchronous TPDOs; SYNC also paces the event timers of event-driven ones."""
        if self.node.nmt.state != "OPERATIONAL":
            return
        for n in range(4):
            if 1 <= self._get(0x1800 + n, 2) <= 240 and (frame := self._tpdo_payload(n)):
                self.network.send_message(*frame)
        self._send_event_tpdos(timers=True)

    def _send_event_tpdos(self, timers: bool = False) -> None:
        """Send event-driven TPDOs (types 254/255) whose payload changed, or (`timers`) whose
        event timer (ms, 0 = off) ran out since they were last sent."""
        if self.node.nmt.state != "OPERATIONAL":
            return
        now = time.monotonic()
        for n in range(4):
            if self._get(0x1800 + n, 2) < 254 or not (frame := self._tpdo_payload(n)):
                continue
            with self._lock:
                last, sent = self._sent.get(n, (None, 0.0))
                timer = self._get(0x1800 + n, 5) / 1000.0
                if frame[1] == last and not (timers and timer and now - sent >= timer):
                    continue
                self._sent[n] = frame[1], now
            self.network.send_message(*frame)

    # -- NMT and faults -----------------------------------------------------------------------
    def boot(self) -> None:
        """Power-on: boot-up message, then PRE-OPERATIONAL (heartbeat per 0x1017)."""
        with self._lock:
            self.state = "SWITCH ON DISABLED"
            self._sent.clear()
        self.node.nmt.send_command(0x81)
        self.node.nmt.send_command(0x80)

    def _on_nmt(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if len(data) != 2:
            return
        command, target = data[0], data[1]
        if target not in (0, self.id):
            return
        if command in NMT_RESET_COMMANDS:
            self._set(ipos.HEARTBEAT_TIME, 0)
            self.boot()
        elif command == 0x01:
            with self._lock:
                self._sent.clear()
            self._send_event_tpdos()

    def inject_fault(self, code: int = 0x2310, mer: int = ipos.MER_OVER_CURRENT) -> None:
        """Drive fault (default: over-current): FAULT state, motion error register `mer`, EMCY
        `code` (none when 0) and the event TPDOs (status, error registers)."""
        with self._lock:
            self.state = "FAULT"
            self.velocity = 0.0
            self.mer |= mer
        if code:
            self.node.emcy.send(code, register=0x01)
        self._send_event_tpdos()

    def stop_heartbeat(self) -> None:
        """Go silent on 0x700+id, as a drive that lost power or its CAN wiring would."""
        self.node.nmt.stop_heartbeat()

    def close(self) -> None:
        self.node.nmt.stop_heartbeat()


class EmulatedCui:
    """A CUI absolute-encoder board on the joint: answers polls with `degrees` (joint degrees,
    settable), sent as the sensor sees it: negated when mounted `reverse`, in [0, 360).
    Only TEO's pull mode is emulated; push start/stop commands are logged and left unanswered."""

    def __init__(self, network: canopen.Network, can_id: int, degrees: float = 0.0,
                 reverse: bool = False) -> None:
        self.network, self.id = network, can_id
        self.degrees, self.reverse = float(degrees), reverse
        self.polls = 0
        network.subscribe(can_id, self._on_command)

    @property
    def raw(self) -> float:
        return (-self.degrees if self.reverse else self.degrees) % 360.0

    def _on_command(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if not data:
            return
        if data[0] == ipos.CUI_POLL:
            self.polls += 1
            self.network.send_message(self.id + ipos.CUI_POLL_REPLY, struct.pack("<f", self.raw))
        else:
            log.debug("CUI %d: command %d not emulated (pull mode only)", self.id, data[0])


class EmulatedDrives:
    """N emulated drives sharing one python-can bus (context manager), each with its CUI.

    `absolute`: joint degrees each drive's CUI reports (default 0); `cui_reverse`: drive ids whose
    CUI is mounted reversed; `silent_cui`: drive ids whose CUI never answers (a broken board)."""

    def __init__(self, ids: Sequence[int], interface: str = "virtual", channel: str = "can0",
                 positions: Mapping[int, int] | None = None, absolute: Mapping[int, float] | None = None,
                 cui_reverse: Collection[int] = (), silent_cui: Collection[int] = ()) -> None:
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = 0.05      # bounds how long close() waits for the receive thread
        self.network.connect(interface=interface, channel=channel, receive_own_messages=False)
        self.drives = {i: EmulatedIpos(self.network, i, (positions or {}).get(i, 0)) for i in ids}
        self.cuis = {i: EmulatedCui(self.network, i + ipos.CUI_ID_OFFSET, (absolute or {}).get(i, 0.0),
                                    i in cui_reverse) for i in ids if i not in silent_cui}
        for drive in self.drives.values():
            drive.boot()

    def __getitem__(self, node_id: int) -> EmulatedIpos:
        return self.drives[node_id]

    def close(self) -> None:
        for drive in self.drives.values():
            drive.close()
        self.network.disconnect()

    def __enter__(self) -> EmulatedDrives:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m modules.controller_manager.emulated_drive",
                                     description="Run emulated Technosoft iPOS drives on a CAN bus.")
    parser.add_argument("--interface", default="virtual", help="python-can interface (virtual, udp_multicast, socketcan)")
    parser.add_argument("--channel", required=True, help="python-can channel")
    parser.add_argument("--ids", type=int, nargs="+", required=True, help="CANopen node ids, e.g. 21 22 23")
    parser.add_argument("--absolute", nargs="*", default=[], metavar="ID=DEG",
                        help="joint position (deg) the CUI beside drive ID reports, e.g. 21=30")
    parser.add_argument("--cui-reverse", type=int, nargs="*", default=[], metavar="ID",
                        help="drive ids whose CUI is mounted reversed (TEO's cui reverse flag)")
    parser.add_argument("--log-level", default="INFO")
    args = parser.parse_args(argv)
    absolute = {}
    for item in args.absolute:
        try:
            node_id, degrees = item.split("=")
            absolute[int(node_id)] = float(degrees)
        except ValueError:
            parser.error(f"--absolute {item!r}: expected ID=DEG, e.g. 21=30")
    logging.basicConfig(level=args.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with EmulatedDrives(args.ids, interface=args.interface, channel=args.channel, absolute=absolute,
                        cui_reverse=args.cui_reverse):
        log.info("emulating iPOS drives %s on %s:%s", args.ids, args.interface, args.channel)
        stop.wait()


if __name__ == "__main__":
    main()
