"""Emulated Technosoft iPOS drives and CUI absolute encoders on a python-can bus, for tests, demos
and the `can_drives` module, without hardware.

Each `EmulatedIpos` is a canopen `LocalNode` serving `ipos.object_dictionary` (SDO server, NMT
slave, heartbeat producer from 0x1017) plus what a real drive adds: the CiA 402 state machine on
the controlword, a PDO engine (RPDOs written into the dictionary, TPDOs with transmission type
1..240 sent on every SYNC, event-driven ones (254/255) when their payload changes and again after
their event timer; inhibit times are not enforced) and a motor model that advances with time (a
thread at 100 Hz, like the drive's own control loop, not on bus accesses): in profile position the
shaft follows a trapezoidal profile (0x6081/0x6083), in profile velocity it ramps to 0x60FF, in CSP
it follows 0x607A limited by 0x6080, in external torque the current follows 0x201C and the shaft
stands still. Software limits 0x607D bound every motion. Outside OPERATION ENABLED the motor
stands and drops its target, so nothing commanded before a stop is carried out later.

The drive is a heartbeat consumer (CiA 301 0x1016): once the master's heartbeat was seen, a
silence longer than the consumer time is its fault reaction: quick stop, FAULT, EMCY 0x8130, MER
bit "CAN error". A controller that dies mid-move therefore stops the arm.

Faults are injected by kind (`FAULTS`) and persist until cleared: an over-current keeps the drive
in FAULT (a fault reset is refused while it lasts), a lost heartbeat silences 0x700+id, a bus
disconnect cuts the drive and its CUI from the bus, a silent CUI stops answering polls, a power
loss takes the drive off the bus and, when cleared, boots it with its dictionary at defaults and
its relative encoder at 0 (as an NMT reset node does).

Beside each iPOS runs an `EmulatedCui`, TEO's absolute encoder on the joint (id + 100). It
reports where the joint really is (from the motor's position and the drive's units), so a
controller that restarts re-reads the arm's true position; the iPOS's relative encoder powers up
at 0 and only the master's copy (0x2081) makes the two agree.
"""
from __future__ import annotations

import logging
import struct
import threading
import time
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import canopen
import numpy as np
from canopen.profiles.p402 import State402

from shared.can import ipos
from shared.robot import load_robot
from shared.robot.profile import trapezoid_step

log = logging.getLogger(__name__)

STATE_BITS = {state: bits for state, (_mask, bits) in State402.SW_MASK.items()}
SW_VOLTAGE_ENABLED, SW_REMOTE, SW_TARGET_REACHED, SW_SETPOINT_ACK = 0x10, 0x200, 0x400, 0x1000
NMT_RESET_COMMANDS = (0x81, 0x82)
SYNC_COB_ID = 0x80
TICK = 0.01           # s between motor-model steps (the drive's loop is 1 ms; 10 ms is plenty here)

FAULTS = {
    "over-current": "drive fault: FAULT, MER over current, EMCY 0x2310; a fault reset is refused while it lasts",
    "heartbeat": "the drive's heartbeat (0x700+id) stops; it still answers SDO",
    "disconnect": "the drive and its CUI are cut from the bus (nothing in, nothing out)",
    "cui": "the CUI absolute encoder stops answering polls",
    "power": "the drive loses power (off the bus); cleared, it boots at defaults with its encoder at 0",
}
"""Injectable fault kinds and what each does, as the `can_drives` RPC lists them."""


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
    """One emulated iPOS drive attached to a canopen `Network`; `counts_per_degree` (the joint's
    gear and encoder, `DriveUnits.counts_per_degree`) tells its CUI where the joint is."""

    def __init__(self, network: canopen.Network, node_id: int, position: int = 0, degrees: float = 0.0,
                 counts_per_degree: float = 1.0) -> None:
        self.id = node_id
        self.network = network
        self.node = canopen.LocalNode(node_id, ipos.object_dictionary(node_id))
        network.add_node(self.node)
        self._lock = threading.RLock()
        self.state = "SWITCH ON DISABLED"
        self.position = float(position)      # counts of the relative encoder
        self.counts_per_degree = counts_per_degree
        self.zero = self.position - degrees * counts_per_degree    # encoder counts at joint 0°
        self.velocity = 0.0                  # counts/s
        self.current = 0                     # drive current units
        self.mer = self.der = 0              # motion / detailed error registers (0x2000 / 0x2002)
        self.pp_target = float(position)     # accepted profile-position target (counts)
        self.faults: set[str] = set()        # injected and not cleared (FAULTS keys)
        self.master_seen: float | None = None     # monotonic time of the master's last heartbeat
        self._controlword = 0
        self._mode = 0
        self._last = time.monotonic()
        self._sent: dict[int, tuple[bytes, float]] = {}    # event TPDO n -> (payload, time sent)
        self.node.add_read_callback(self._on_read)
        self.node.add_write_callback(self._on_write)
        network.subscribe(SYNC_COB_ID, self._on_sync)
        network.subscribe(0, self._on_nmt)
        network.subscribe(0x700 + ipos.MASTER_NODE_ID, self._on_master_heartbeat)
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
    def online(self) -> bool:
        """On the bus and powered: frames reach it and leave it."""
        return not self.faults & {"disconnect", "power"}

    @property
    def mode(self) -> int:
        """Mode of operation in force (0x6061)."""
        return self._mode

    @property
    def degrees(self) -> float:
        """Where the joint really is (what its CUI measures), whatever the relative encoder says."""
        return (self.position - self.zero) / self.counts_per_degree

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
                self.zero += float(value) - self.position
                self.position = self.pp_target = float(value)
            elif index == ipos.MODES_OF_OPERATION:
                self._mode = int(value)
                self.pp_target, self.velocity = self.position, 0.0
                self._set(ipos.TARGET_POSITION, int(round(self.position)))
            elif index == ipos.HEARTBEAT_TIME and "heartbeat" in self.faults:
                self.node.nmt.stop_heartbeat()       # canopen's NMT callback (before this one) restarted it
        if index in (ipos.CONTROLWORD, ipos.MODES_OF_OPERATION):
            self._send_event_tpdos()

    def _on_controlword(self, word: int) -> None:
        rising = word & ~self._controlword
        if self.state == "FAULT" and rising & ipos.CW_FAULT_RESET:
            if "over-current" in self.faults:
                log.info("drive %d: fault reset refused, the over-current persists", self.id)
            else:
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
            self.velocity, self.current, self.pp_target = 0.0, 0, self.position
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

    def tick(self, gap: float = 0.0) -> None:
        """One step of the drive's own loop: the motor moves, the master's heartbeat is watched.
        `gap`: seconds since the previous step; when this process itself stood still for half the
        consumer time, its receive thread is behind too and a silence says nothing about the master."""
        with self._lock:
            self._advance()
            consumer = self._get(ipos.CONSUMER_HEARTBEAT_TIME, 1)
            timeout = (consumer & 0xFFFF) / 1000.0
            if gap > timeout / 2 and self.master_seen is not None:
                self.master_seen = time.monotonic()
            lost = ("power" not in self.faults and timeout > 0 and consumer >> 16 == ipos.MASTER_NODE_ID
                    and self.master_seen is not None and time.monotonic() - self.master_seen > timeout)
            if lost:
                self.master_seen = None             # one reaction per silence
        if lost:
            log.warning("drive %d: master heartbeat lost for %.0f ms: quick stop, FAULT", self.id, timeout * 1000)
            self._fault(ipos.EMCY_HEARTBEAT, ipos.MER_CAN_ERROR)

    def _on_master_heartbeat(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if self.online:
            self.master_seen = time.monotonic()

    # -- PDO engine ----------------------------------------------------------------------------
    def _on_rpdo(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if not self.online:
            return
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
        if self.node.nmt.state != "OPERATIONAL" or not self.online:
            return
        for n in range(4):
            if 1 <= self._get(0x1800 + n, 2) <= 240 and (frame := self._tpdo_payload(n)):
                self.network.send_message(*frame)
        self._send_event_tpdos(timers=True)

    def _send_event_tpdos(self, timers: bool = False) -> None:
        """Send event-driven TPDOs (types 254/255) whose payload changed, or (`timers`) whose
        event timer (ms, 0 = off) ran out since they were last sent."""
        if self.node.nmt.state != "OPERATIONAL" or not self.online:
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
        """Power-on or reset node: the dictionary at its defaults, the relative encoder at 0 (the
        joint stays where it is), boot-up message, then PRE-OPERATIONAL (heartbeat per 0x1017)."""
        with self._lock:
            self._advance()
            self.node.data_store.clear()
            self.zero -= self.position
            self.position = self.pp_target = self.velocity = 0.0
            self.state, self._mode, self._controlword, self.current = "SWITCH ON DISABLED", 0, 0, 0
            self.mer = self.der = 0
            self.master_seen = None
            self._sent.clear()
        self.node.nmt.stop_heartbeat()
        self.power_on()

    def power_on(self) -> None:
        """Boot-up message, then PRE-OPERATIONAL (its heartbeat from 0x1017, 0 by default)."""
        self.node.nmt.send_command(0x81)
        self.node.nmt.send_command(0x80)

    def _on_nmt(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if len(data) != 2 or not self.online:
            return
        command, target = data[0], data[1]
        if target not in (0, self.id):
            return
        if command in NMT_RESET_COMMANDS:
            self.boot()
        elif command == 0x01:
            with self._lock:
                self._sent.clear()
            self._send_event_tpdos()

    def _fault(self, code: int, mer: int) -> None:
        """Fault reaction: the motor stops, FAULT, motion error register `mer`, EMCY `code` (none
        when 0) and the event TPDOs (status, error registers)."""
        with self._lock:
            self._advance()
            self.state = "FAULT"
            self.velocity, self.pp_target = 0.0, self.position
            self.mer |= mer
        if code and self.online:
            self.node.emcy.send(code, register=0x01)
        self._send_event_tpdos()

    def inject_fault(self, code: int = 0x2310, mer: int = ipos.MER_OVER_CURRENT) -> None:
        """A one-off drive fault (default: over-current) that a fault reset clears."""
        self._fault(code, mer)

    def inject(self, kind: str) -> None:
        """Start a lasting fault of `kind` (a key of FAULTS) until `clear(kind)`."""
        if kind not in FAULTS:
            raise ValueError(f"unknown fault {kind!r}; known: {', '.join(FAULTS)}")
        was_online = self.online
        self.faults.add(kind)
        if kind == "over-current":
            self._fault(0x2310, ipos.MER_OVER_CURRENT)
        elif kind == "heartbeat" or (was_online and not self.online):
            self.node.nmt.stop_heartbeat()
        if was_online and not self.online:
            self.network.unsubscribe(self.node.sdo.rx_cobid, self.node.sdo.on_request)
            self.network.unsubscribe(0, self.node.nmt.on_command)
            if kind == "power":
                with self._lock:
                    self._advance()
                    self.state, self.velocity, self.current = "NOT READY TO SWITCH ON", 0.0, 0
        log.info("drive %d: fault %s injected", self.id, kind)

    def clear(self, kind: str) -> None:
        """End a lasting fault; the drive's state is what the fault left (a FAULT stays until the
        master resets it), a restored power boots the drive."""
        if kind not in self.faults:
            return
        was_online = self.online
        self.faults.discard(kind)
        if not was_online and self.online:
            self.network.subscribe(self.node.sdo.rx_cobid, self.node.sdo.on_request)
            self.network.subscribe(0, self.node.nmt.on_command)
        if kind == "power" and self.online:
            self.boot()
        elif kind in ("heartbeat", "disconnect") and self.online and "heartbeat" not in self.faults:
            self.node.nmt.start_heartbeat(self._get(ipos.HEARTBEAT_TIME))      # per 0x1017, as before
        log.info("drive %d: fault %s cleared", self.id, kind)

    def stop_heartbeat(self) -> None:
        """Go silent on 0x700+id, as a drive that lost power or its CAN wiring would."""
        self.inject("heartbeat")

    def report(self) -> dict[str, Any]:
        """State, mode, position (counts and joint degrees) and faults, as the drives' RPC shows it."""
        with self._lock:
            self._advance()
            return {"id": self.id, "state": self.state, "nmt": self.node.nmt.state,
                    "mode": next((m for m, code in ipos.OPMODE.items() if code == self._mode), self._mode),
                    "counts": int(round(self.position)), "degrees": round(self.degrees, 4),
                    "velocity": round(self.velocity / self.counts_per_degree, 4),
                    "mer": self.mer, "mer_bits": ipos.bit_names(ipos.MER_BITS, self.mer),
                    "faults": sorted(self.faults)}

    def close(self) -> None:
        self.node.nmt.stop_heartbeat()


class EmulatedCui:
    """A CUI absolute-encoder board on the joint of `drive`: answers polls with where the joint
    is, sent as the sensor sees it: negated when mounted `reverse`, in [0, 360). Only TEO's pull
    mode is emulated; push start/stop commands are logged and left unanswered."""

    def __init__(self, network: canopen.Network, can_id: int, drive: EmulatedIpos, reverse: bool = False) -> None:
        self.network, self.id, self.drive = network, can_id, drive
        self.reverse = reverse
        self.polls = 0
        network.subscribe(can_id, self._on_command)

    @property
    def degrees(self) -> float:
        return self.drive.degrees

    @property
    def raw(self) -> float:
        return (-self.degrees if self.reverse else self.degrees) % 360.0

    def _on_command(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if not data or self.drive.faults & {"cui", "disconnect"}:
            return
        if data[0] == ipos.CUI_POLL:
            self.polls += 1
            self.network.send_message(self.id + ipos.CUI_POLL_REPLY, struct.pack("<f", self.raw))
        else:
            log.debug("CUI %d: command %d not emulated (pull mode only)", self.id, data[0])


def drive_units(robot: str) -> dict[int, ipos.DriveUnits]:
    """Every drive of a robot file by CAN id."""
    return {j.drive.can_id: ipos.DriveUnits(j.drive) for part in load_robot(robot).parts.values()
            for j in part.joints if j.drive is not None}


class EmulatedDrives:
    """N emulated drives sharing one python-can bus (context manager), each with its CUI, and
    the thread that runs their motors.

    `positions`: relative-encoder counts at power-on (default 0); `absolute`: joint degrees where
    each joint is (what its CUI reports; default 0); `cui_reverse`: drive ids whose CUI is
    mounted reversed; `silent_cui`: drive ids whose CUI never answers (a broken board); `robot`:
    the robot file whose drives (by id) give gear and encoder, so the CUI follows the motor;
    `bus_options`: further python-can keywords (a Zenoh session for the `zenoh` interface)."""

    def __init__(self, ids: Sequence[int], interface: str = "virtual", channel: str = "can0",
                 positions: Mapping[int, int] | None = None, absolute: Mapping[int, float] | None = None,
                 cui_reverse: Collection[int] = (), silent_cui: Collection[int] = (), robot: str = "teo",
                 bus_options: Mapping[str, Any] | None = None) -> None:
        units = drive_units(robot)
        if unknown := [i for i in ids if i not in units]:
            raise ValueError(f"drive ids {unknown} are not in robot {robot!r} (its ids: {sorted(units)})")
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = 0.05      # bounds how long close() waits for the receive thread
        self.network.connect(interface=interface, channel=channel, receive_own_messages=False,
                             **dict(bus_options or {}))
        self.drives = {i: EmulatedIpos(self.network, i, (positions or {}).get(i, 0), (absolute or {}).get(i, 0.0),
                                       units[i].counts_per_degree) for i in ids}
        self.cuis = {i: EmulatedCui(self.network, i + ipos.CUI_ID_OFFSET, self.drives[i], i in cui_reverse)
                     for i in ids}
        for i in silent_cui:
            self.drives[i].inject("cui")
        for drive in self.drives.values():
            drive.power_on()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"emulated-drives-{channel}", daemon=True)
        self._thread.start()

    def __getitem__(self, node_id: int) -> EmulatedIpos:
        return self.drives[node_id]

    def inject(self, node_id: int, kind: str) -> None:
        """Start a lasting fault (FAULTS) on a drive (`cui`: on its CUI)."""
        self.drives[node_id].inject(kind)

    def clear(self, node_id: int, kind: str | None = None) -> None:
        """End one lasting fault of a drive, or all of them."""
        for k in [kind] if kind else sorted(self.drives[node_id].faults):
            self.drives[node_id].clear(k)

    def _run(self) -> None:
        last = next_tick = time.monotonic()
        while not self._stop.wait(max(0.0, next_tick - time.monotonic())):
            now = time.monotonic()
            for drive in self.drives.values():
                drive.tick(now - last)
            last, next_tick = now, max(next_tick + TICK, now)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        for drive in self.drives.values():
            drive.close()
        self.network.disconnect()

    def __enter__(self) -> EmulatedDrives:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
