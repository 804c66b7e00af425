"""CAN back end: CiA 402 Technosoft iPOS drives over python-can + canopen, as TEO runs them.

Per drive, `open()` runs TEO's initialisation (yarp-devices ICanBusSharerImpl::initialize): SDO
ping (0x1000, firmware 0x100A, product/serial 0x1018, kept in `status()`), software limits
0x607D and profile speed and acceleration 0x6081/0x6083 from the robot file; the joint's CUI
absolute encoder (if the robot file names one) polled and copied into the relative encoder
(0x2081), so the joint starts where it really is; TPDO1 = 0x1002 (statusword + MSR) + mode
display and TPDO2 = error registers 0x2000 + 0x2002 (on change; inhibit and event timers from
TEO's common-ipos.ini), TPDO3 = position 0x6063 + current 0x6077 on every SYNC; heartbeat
producer 0x1017 = 100 ms and heartbeat consumer 0x1016 of the controller (which produces its own
heartbeat as node `ipos.MASTER_NODE_ID`, 0x7F, every `heartbeat_period`: a drive that stops
hearing it quick-stops into FAULT, so a controller that dies mid-move stops the arm), NMT start,
then SWITCH ON DISABLED → SWITCHED ON → mode → OPERATION ENABLED. A drive found in FAULT at
start-up is left there and reported, for an explicit `fidl`.

A control thread sends the streamed setpoints (RPDO3: 0x607A in posd, 0x201C in torq) and then
SYNC every `sync_period` (20 ms on TEO); it also watches heartbeats. A drive whose heartbeat is
older than `heartbeat_timeout`, that sent a boot-up message (it restarted: power loss), whose
statusword says FAULT, whose motion error register has a bit set, that sent an EMCY, or whose CUI
stopped answering (polled every `cui_timeout`, beyond TEO, which reads it only at start-up) is
faulted: sent a CiA 402 quick stop on RPDO1 (it stops if the bus still reaches it), reported by
`faults()` and refused commands until recovered. Recovery is explicit: `set_mode(j, idl)` on a
faulted drive (YARP's force idle, `set icmd cmod J fidl`) runs `recover()`: a fault reset, or for
a lost heartbeat, a restarted drive or a silent CUI, an NMT reset node and TEO's initialisation
again once the drive answers (the CUI read first: the joint keeps its true position); when the
drive does not answer the fault stays and the reason is raised. Frames from the drives with the
wrong length are dropped and counted in `malformed`.
"""
from __future__ import annotations

import contextlib
import logging
import struct
import threading
import time
import uuid
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

import canopen
import numpy as np
from canopen.profiles.p402 import State402

from modules.controller_manager.backends.base import (Backend, BackendError, FaultError, JointReading, PartContext,
                                                      Setting)
from shared.contracts import keys
from shared.can import ipos
from shared.can.emulated import EmulatedDrives
from shared.contracts.board import Mode
from shared.robot.model import Joint

log = logging.getLogger(__name__)

TPDO1_FORMAT, TPDO2_FORMAT, TPDO3_FORMAT = struct.Struct("<HHb"), struct.Struct("<HH"), struct.Struct("<ih")
CUI_FORMAT = struct.Struct("<f")
STATE_TIMEOUT = 0.5      # s to reach each CiA 402 state
NMT_RESET_NODE, NMT_OPERATIONAL = 0x81, 0x05
QUICK_STOP_FRAME = struct.pack("<H", State402.CW_QUICK_STOP)    # RPDO1 = controlword, as on the iPOS


def drive_state(statusword: int) -> str:
    """CiA 402 state name for a statusword."""
    for state, (mask, bits) in State402.SW_MASK.items():
        if statusword & mask == bits:
            return state
    return "UNKNOWN"


class _Drive:
    """What the back end knows about one drive: its node, units and latest feedback."""

    def __init__(self, joint: Joint, network: canopen.Network) -> None:
        if joint.drive is None:
            raise BackendError(f"joint {joint.name} has no drive in the robot file")
        self.joint = joint
        self.units = ipos.DriveUnits(joint.drive)
        self.id = joint.drive.can_id
        self.node = canopen.RemoteNode(self.id, ipos.object_dictionary(self.id))
        network.add_node(self.node)
        self.mode = Mode.IDL
        self.statusword = 0
        self.counts: int | None = None
        self.current = 0
        self.stamp = 0.0
        self.velocity = 0.0          # deg/s, finite difference of TPDO3 samples
        self.setpoint: int | None = None
        self.fault: str | None = None
        self.reinit = False          # the fault needs an NMT reset and initialisation, not just a fault reset
        self.recovering = False      # recover() runs: its own reset's boot-up is no fault
        self.msr = self.mer = self.der = 0
        self.identity: dict[str, Any] = {}
        self.cui_id = joint.drive.absolute_encoder_id
        self.cui_reading: float | None = None      # latest raw CUI poll reply (sensor degrees)
        self.cui_replied = threading.Event()
        self.cui_stamp = 0.0                       # monotonic time of the latest CUI reply
        self.absolute: float | None = None         # joint degrees copied at start-up


class CanBackend(Backend):
    """One part's iPOS drives on one CAN bus (`interface`/`channel` as python-can takes them)."""

    kind = "can"

    def __init__(self, joints: Sequence[Joint], interface: str = "socketcan", channel: str = "can3",
                 bitrate: int = 1_000_000, sync_period: float = 0.02, heartbeat_period: float = 0.1,
                 heartbeat_timeout: float = 0.5, ref_speed: float = 10.0, ref_acceleration: float = 10.0,
                 initial_mode: str = "pos", cui_timeout: float = ipos.CUI_TIMEOUT,
                 cui_retries: int = ipos.CUI_RETRIES, cui_reverse: Mapping[int, bool] | None = None,
                 consumer_timeout: float = 1.0, cui_watch: float = ipos.CUI_TIMEOUT * ipos.CUI_RETRIES,
                 sdo_timeout: float = 1.0, bus_options: Mapping[str, Any] | None = None) -> None:
        """`cui_reverse` maps CUI ids to their reverse flag where it differs from the drive's
        (equal on TEO's arms, not on every leg joint); `consumer_timeout`: the drives' consumer
        time of the controller's heartbeat (0x1016; 10 periods, so a loaded controller is not
        mistaken for a dead one); `cui_watch`: a CUI silent this long (by default what TEO allows
        its polls at start-up) faults its joint (0: never polled after start-up); `sdo_timeout`:
        how long an SDO answer may take (canopen's 0.3 s is exceeded on a loaded machine's
        cross-process bus, and a late answer is then taken for the next request's);
        `bus_options`: further python-can keywords (`session` for zenoh)."""
        super().__init__(joints)
        self.cui_timeout, self.cui_retries = cui_timeout, cui_retries
        self.cui_reverse = dict(cui_reverse or {})
        self.interface, self.channel, self.bitrate = interface, channel, bitrate
        self.sync_period, self.heartbeat_period = sync_period, heartbeat_period
        self.heartbeat_timeout, self.consumer_timeout, self.cui_watch = heartbeat_timeout, consumer_timeout, cui_watch
        self.bus_options = dict(bus_options or {})
        self.ref_speed, self.ref_acceleration = ref_speed, ref_acceleration
        self.initial_mode = Mode(initial_mode)
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = 0.05      # bounds how long close() waits for the receive thread
        self.drives = [_Drive(j, self.network) for j in self.joints]
        for drive in self.drives:
            drive.node.sdo.RESPONSE_TIMEOUT = sdo_timeout
            drive.node.sdo.MAX_RETRIES = 2           # one retry: a reply lost in a stall is asked again
        self.malformed: Counter[str] = Counter()
        self._sdo_lock = threading.Lock()      # one SDO transfer at a time per bus
        self._state_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._opened = False         # every drive initialised: the CUIs are watched from then on

    @classmethod
    def for_part(cls, context: PartContext, *, interface: str, channel: dict[str, str], bitrate: int,
                 sync_period: float, emulate: bool) -> CanBackend:
        """The part's drives on `channel[part]`; with `emulate`, on emulated drives on a virtual bus
        of their own in this process (python-can's virtual bus does not cross processes), kept
        running until `context.resources` closes. The `zenoh` interface takes the channel as the
        chunk of the key `<prefix>/can/<channel>` on the controller's own session (the drives of
        `python -m modules.can_drives` are there)."""
        if not log.isEnabledFor(logging.DEBUG):
            logging.getLogger("canopen").setLevel(logging.WARNING)   # one INFO line per NMT/PDO step
        part, options = context.part, {}
        if emulate:
            interface, bus = "virtual", f"emulated-{part.name}-{uuid.uuid4().hex[:8]}"
            context.resources.enter_context(EmulatedDrives([j.drive.can_id for j in part.joints], channel=bus,
                                                           cui_reverse=[j.drive.can_id for j in part.joints
                                                                        if j.drive.reverse]))
        elif part.name in channel:
            bus = channel[part.name]
        else:
            raise ValueError(f"no CAN channel for part {part.name}; give --channel {part.name}=can3")
        if interface == "zenoh" and not emulate:
            bus, options = keys.can_bus(context.prefix, bus), {"session": context.node.session}
        return cls(part.joints, interface=interface, channel=bus, bitrate=bitrate, sync_period=sync_period,
                   bus_options=options)

    # -- set-up -----------------------------------------------------------------------------
    def open(self) -> None:
        kwargs = {"bitrate": self.bitrate} if self.interface not in ("virtual", "udp_multicast", "zenoh") else {}
        self.network.connect(interface=self.interface, channel=self.channel, **kwargs, **self.bus_options)
        for drive in self.drives:
            self._subscribe(drive)
        self.network.send_periodic(0x700 + ipos.MASTER_NODE_ID, [NMT_OPERATIONAL], self.heartbeat_period)
        self._thread = threading.Thread(target=self._run, name=f"can-sync-{self.channel}", daemon=True)
        self._thread.start()
        try:
            for j in range(self.dof):
                self._initialize(j)
            self._wait_feedback()
            for drive in self.drives:                  # the CUIs' watch starts now
                drive.cui_stamp = time.monotonic()
            self._opened = True
        except BaseException:
            self.close()
            raise

    def _subscribe(self, drive: _Drive) -> None:
        def checked(name: str, size: int, handler, at_least: bool = False):  # noqa: ANN001, ANN202
            def on_frame(can_id: int, data: bytearray, timestamp: float) -> None:
                if len(data) < size if at_least else len(data) != size:
                    self.malformed[name] += 1
                    if self.malformed[name] in (1, 10, 100, 1000):
                        log.warning("drive %d: %s with %d bytes (expected %d) ignored; %d so far",
                                    drive.id, name, len(data), size, self.malformed[name])
                    return
                handler(drive, bytes(data), timestamp)
            return on_frame
        net = self.network
        net.subscribe(0x180 + drive.id, checked("TPDO1", TPDO1_FORMAT.size, self._on_status))
        net.subscribe(0x280 + drive.id, checked("TPDO2", TPDO2_FORMAT.size, self._on_errors))
        if drive.cui_id is not None:
            net.subscribe(drive.cui_id + ipos.CUI_POLL_REPLY,
                          checked("CUI", CUI_FORMAT.size, self._on_cui, at_least=True))
        net.subscribe(0x380 + drive.id, checked("TPDO3", TPDO3_FORMAT.size, self._on_encoder))
        net.subscribe(0x80 + drive.id, checked("EMCY", 8, self._on_emcy))
        net.subscribe(0x700 + drive.id, checked("heartbeat", 1, self._on_heartbeat))

    def _on_heartbeat(self, drive: _Drive, data: bytes, timestamp: float) -> None:
        if data[0] == 0 and drive.counts is not None and not drive.recovering and not self._stop.is_set():
            self._set_fault(drive, "boot-up message: the drive restarted (power loss or reset)", reinit=True)

    def _on_status(self, drive: _Drive, data: bytes, timestamp: float) -> None:
        drive.statusword, drive.msr, _mode = TPDO1_FORMAT.unpack(data)
        if drive_state(drive.statusword) in ("FAULT", "FAULT REACTION ACTIVE"):
            self._set_fault(drive, f"drive fault (statusword 0x{drive.statusword:04X})")

    def _on_errors(self, drive: _Drive, data: bytes, timestamp: float) -> None:
        mer, der = TPDO2_FORMAT.unpack(data)
        if der & ~drive.der:
            log.warning("drive %d (%s): detailed error register 0x%04X: %s", drive.id, drive.joint.name,
                        der, ", ".join(ipos.bit_names(ipos.DER_BITS, der)))
        drive.mer, drive.der = mer, der
        if mer:
            self._set_fault(drive, f"motion error register 0x{mer:04X}: "
                                   f"{', '.join(ipos.bit_names(ipos.MER_BITS, mer))}")

    def _on_cui(self, drive: _Drive, data: bytes, timestamp: float) -> None:
        if data[3] == ipos.CUI_PIC_ERROR:
            log.warning("CUI %d (%s): error reply %s", drive.cui_id, drive.joint.name, data.hex(" "))
            return
        drive.cui_reading = CUI_FORMAT.unpack_from(data)[0]
        drive.cui_stamp = time.monotonic()
        drive.cui_replied.set()

    def _on_encoder(self, drive: _Drive, data: bytes, timestamp: float) -> None:
        counts, current = TPDO3_FORMAT.unpack(data)
        with self._state_lock:
            if drive.counts is not None and timestamp > drive.stamp:
                drive.velocity = drive.units.degrees(counts - drive.counts) / (timestamp - drive.stamp)
            drive.counts, drive.current, drive.stamp = counts, current, timestamp

    def _on_emcy(self, drive: _Drive, data: bytes, timestamp: float) -> None:
        code, register = struct.unpack_from("<HB", data)
        if code:
            self._set_fault(drive, f"EMCY 0x{code:04X} ({canopen.emcy.EmcyError(code, register, data[3:], timestamp).get_desc()})")

    def _set_fault(self, drive: _Drive, reason: str, reinit: bool = False) -> None:
        """Latch a fault and quick-stop the drive (if the bus still reaches it); further reasons
        (EMCY, statusword, MER of one event) are appended."""
        with self._state_lock:
            drive.reinit |= reinit
            if drive.fault is not None and reason in drive.fault:
                return
            first = drive.fault is None
            drive.fault = reason if first else f"{drive.fault}; {reason}"
            drive.setpoint = None
        log.error("drive %d (%s) faulted: %s", drive.id, drive.joint.name, reason)
        if first and self.network.bus is not None:
            self.network.send_message(0x200 + drive.id, QUICK_STOP_FRAME)

    def _sdo(self, drive: _Drive, index: int, value: int | None = None, sub: int | None = None) -> int | str:
        """Read (value None) or write one object, naming the drive and object on failure."""
        obj = drive.node.sdo[index] if sub is None else drive.node.sdo[index][sub]
        try:
            with self._sdo_lock:
                if value is None:
                    return obj.raw
                obj.raw = value
                return value
        except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
            where = f"0x{index:04X}" + ("" if sub is None else f":{sub:02X}")
            raise BackendError(f"drive {drive.id} ({drive.joint.name}) SDO {where}: {exc}") from exc

    def _initialize(self, j: int, mode: Mode | None = None, counts: int | None = None) -> None:
        """TEO's initialisation, ending in `mode` (the initial one by default); `counts` is copied
        into the relative encoder of a joint without a CUI (its last known position)."""
        drive, units = self.drives[j], self.drives[j].units
        self._sdo(drive, 0x1000)                                          # ping
        drive.identity = {"firmware": str(self._sdo(drive, 0x100A)),
                          "product_code": int(self._sdo(drive, 0x1018, sub=2)),
                          "serial": int(self._sdo(drive, 0x1018, sub=4))}
        log.info("drive %d (%s): firmware %s, product 0x%X, serial %s", drive.id, drive.joint.name,
                 drive.identity["firmware"], drive.identity["product_code"], drive.identity["serial"])
        lo, hi = units.position_limits(drive.joint.lower, drive.joint.upper)
        self._sdo(drive, ipos.SOFTWARE_LIMITS, lo, sub=1)
        self._sdo(drive, ipos.SOFTWARE_LIMITS, hi, sub=2)
        self._sdo(drive, ipos.MAX_SPEED, abs(units.speed(drive.joint.max_velocity)))
        self.set_ref_speed(j, self.ref_speed)
        self.set_ref_acceleration(j, self.ref_acceleration)
        if drive.cui_id is not None:
            drive.absolute = self._read_absolute(drive)
            if not drive.joint.within(drive.absolute):
                log.warning("joint %s starts at %.2f deg, outside its soft limits [%g, %g]", drive.joint.name,
                            drive.absolute, drive.joint.lower, drive.joint.upper)
            self._sdo(drive, ipos.SET_ACTUAL_POSITION, units.counts(drive.absolute))
        elif counts is not None:
            log.warning("joint %s has no absolute encoder: its last known position (%d counts) restored",
                        drive.joint.name, counts)
            self._sdo(drive, ipos.SET_ACTUAL_POSITION, counts)
        self._sdo(drive, ipos.INTERPOLATION_PERIOD, int(self.sync_period * 1000), sub=1)
        self._sdo(drive, ipos.INTERPOLATION_PERIOD, -3, sub=2)
        with self._sdo_lock:
            self._configure_tpdo(drive.node.tpdo[1], [ipos.MANUFACTURER_STATUS, ipos.MODES_DISPLAY], 255,
                                 ipos.TPDO1_INHIBIT, ipos.TPDO1_EVENT)
            self._configure_tpdo(drive.node.tpdo[2], [ipos.MOTION_ERROR, ipos.DETAILED_ERROR], 255,
                                 ipos.TPDO2_INHIBIT)
            self._configure_tpdo(drive.node.tpdo[3], [ipos.POSITION_INTERNAL, ipos.TORQUE_ACTUAL], 1)
        self._sdo(drive, ipos.HEARTBEAT_TIME, int(self.heartbeat_period * 1000))
        self._sdo(drive, ipos.CONSUMER_HEARTBEAT_TIME,
                  ipos.MASTER_NODE_ID << 16 | int(self.consumer_timeout * 1000), sub=1)
        drive.node.nmt.state = "OPERATIONAL"
        if drive_state(word := int(self._sdo(drive, ipos.STATUSWORD))) == "FAULT" and not drive.recovering:
            mer = int(self._sdo(drive, ipos.MOTION_ERROR))
            self._set_fault(drive, f"in FAULT at start-up (statusword 0x{word:04X}, motion error register "
                                   f"0x{mer:04X}: {', '.join(ipos.bit_names(ipos.MER_BITS, mer)) or 'none'})")
            return
        self._walk(drive, [(State402.CW_SHUTDOWN, "READY TO SWITCH ON"),
                           (State402.CW_SWITCH_ON, "SWITCHED ON")])
        self.set_mode(j, self.initial_mode if mode is None else mode)

    def _read_absolute(self, drive: _Drive) -> float:
        """Poll the joint's CUI (TEO's pull mode) and return its reading in joint degrees."""
        reverse = self.cui_reverse.get(drive.cui_id, drive.joint.drive.reverse)
        for _attempt in range(self.cui_retries):
            drive.cui_replied.clear()
            self.network.send_message(drive.cui_id, bytes([ipos.CUI_POLL]))
            if drive.cui_replied.wait(self.cui_timeout):
                try:
                    return ipos.cui_degrees(drive.cui_reading, reverse)
                except ValueError as exc:
                    log.warning("CUI %d (%s): %s; polling again", drive.cui_id, drive.joint.name, exc)
        raise BackendError(f"joint {drive.joint.name} (drive {drive.id}): absolute encoder CUI {drive.cui_id} "
                           f"gave no valid reading to {self.cui_retries} polls of {self.cui_timeout:g} s "
                           f"(COB-ID 0x{drive.cui_id:03X}, replies expected on "
                           f"0x{drive.cui_id + ipos.CUI_POLL_REPLY:03X}); is the encoder board powered and wired?")

    @staticmethod
    def _configure_tpdo(tpdo: canopen.pdo.PdoMap, objects: list[int], trans_type: int,
                        inhibit: float | None = None, event: float | None = None) -> None:
        """Map `objects` on `tpdo`; `inhibit`/`event` (s) for event-driven (254/255) ones."""
        tpdo.clear()
        for index in objects:
            tpdo.add_variable(index)
        tpdo.trans_type = trans_type
        tpdo.cob_id = tpdo.predefined_cob_id
        tpdo.enabled = True
        if inhibit is not None:
            tpdo.inhibit_time = round(inhibit * 10_000)      # in 100 µs
        tpdo.event_timer = round(event * 1000) if event else None
        try:
            tpdo.save()
        except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
            raise BackendError(f"drive {tpdo.pdo_node.node.id}: configuring {tpdo.name}: {exc}") from exc

    def _walk(self, drive: _Drive, steps: list[tuple[int, str]]) -> None:
        """Send controlwords and wait for each expected CiA 402 state (statusword over SDO)."""
        for word, wanted in steps:
            self._sdo(drive, ipos.CONTROLWORD, word)
            deadline = time.monotonic() + STATE_TIMEOUT
            while (state := drive_state(int(self._sdo(drive, ipos.STATUSWORD)))) != wanted:
                if time.monotonic() > deadline:
                    raise BackendError(f"drive {drive.id} ({drive.joint.name}) stayed in {state} "
                                       f"instead of {wanted} after controlword 0x{word:04X}")
                time.sleep(0.002)

    def _wait_feedback(self, timeout: float = 1.0) -> None:
        deadline = time.monotonic() + timeout
        while missing := [d.id for d in self.drives if d.counts is None]:
            if time.monotonic() > deadline:
                raise BackendError(f"no TPDO3 (encoder) from drives {missing} on {self.channel} "
                                   f"within {timeout:g} s")
            time.sleep(self.sync_period / 2)

    # -- control ----------------------------------------------------------------------------
    def reset_fault(self, j: int) -> None:
        """CiA 402 fault reset (rising edge of controlword bit 7), then SWITCHED ON (idle), as
        TEO's force idle does; the fault is cleared once the drive has left FAULT."""
        drive = self.drives[j]
        self._sdo(drive, ipos.CONTROLWORD, State402.CW_DISABLE_VOLTAGE)
        try:
            self._walk(drive, [(ipos.CW_FAULT_RESET, "SWITCH ON DISABLED")])
        except BackendError as exc:
            mer = int(self._sdo(drive, ipos.MOTION_ERROR))
            raise BackendError(f"{exc}: the fault persists (motion error register 0x{mer:04X}: "
                               f"{', '.join(ipos.bit_names(ipos.MER_BITS, mer)) or 'none'}); "
                               f"it stays faulted") from exc
        with self._state_lock:
            drive.fault, drive.mode, drive.setpoint = None, Mode.IDL, None
        self._walk(drive, [(State402.CW_SHUTDOWN, "READY TO SWITCH ON"),
                           (State402.CW_SWITCH_ON, "SWITCHED ON")])
        self._sdo(drive, ipos.MODES_OF_OPERATION, ipos.OPMODE["idl"])
        log.info("drive %d (%s): fault reset, idle", drive.id, drive.joint.name)

    def recover(self, j: int, answer_timeout: float = 1.0) -> None:
        """Explicit recovery of a faulted joint, to idle: a fault reset; or, after a lost
        heartbeat, a restart or a silent CUI, NMT reset node, wait for the drive to answer and
        initialise it again. Raises BackendError with the reason (and the fault stays) when the
        CUI or the drive does not answer."""
        drive = self.drives[j]
        log.info("drive %d (%s): recovering from: %s", drive.id, drive.joint.name, drive.fault)
        if not drive.reinit:
            self.reset_fault(j)
            return
        counts = drive.counts
        if drive.cui_id is not None:
            self._read_absolute(drive)             # before anything changes: a silent CUI fails here
        else:
            with contextlib.suppress(BackendError):      # newer than the last TPDO3, if it answers
                counts = int(self._sdo(drive, ipos.POSITION_ACTUAL))
        drive.recovering = True
        try:
            drive.node.nmt.send_command(NMT_RESET_NODE)
            deadline = time.monotonic() + answer_timeout
            while True:
                try:
                    self._sdo(drive, 0x1000)
                    break
                except BackendError as exc:
                    if time.monotonic() > deadline:
                        raise BackendError(f"joint {j} ({drive.joint.name}): drive {drive.id} does not answer "
                                           f"after an NMT reset node ({exc}); it stays faulted: is it powered "
                                           f"and on the bus?") from exc
            self._initialize(j, Mode.IDL, counts)
            try:
                drive.node.nmt.wait_for_heartbeat(self.heartbeat_timeout + self.heartbeat_period)
            except canopen.nmt.NmtError as exc:
                raise BackendError(f"joint {j} ({drive.joint.name}): drive {drive.id} answers but sends no "
                                   f"heartbeat after its initialisation; it stays faulted") from exc
        finally:
            drive.recovering = False
        with self._state_lock:
            drive.fault, drive.reinit, drive.mode, drive.setpoint = None, False, Mode.IDL, None
        log.info("drive %d (%s): NMT reset and initialised again, idle", drive.id, drive.joint.name)

    def quick_stop(self, joints: list[int]) -> None:
        """CiA 402 quick stop of these joints' drives (RPDO1, no answer awaited: it works while an
        SDO would time out); streamed setpoints stop. A `pos` command afterwards enables the drive
        again (controlword enable operation), which is how the board holds a stopped joint."""
        stopped = []
        for j in joints:
            drive = self.drives[j]
            with self._state_lock:
                drive.setpoint = None
                if drive_state(drive.statusword) != "OPERATION ENABLED":
                    continue                  # not moving; a quick stop would only disable it
            self.network.send_message(0x200 + drive.id, QUICK_STOP_FRAME)
            stopped.append(j)
        log.warning("quick stop of joints %s", stopped)

    def set_mode(self, j: int, mode: Mode) -> None:
        drive, mode = self.drives[j], Mode(mode)
        if drive.fault and not drive.recovering and mode == Mode.IDL:
            self.recover(j)
            return
        if drive.fault and not drive.recovering:
            raise FaultError(f"joint {j} ({drive.joint.name}) is faulted: {drive.fault}; "
                             f"'set icmd cmod {j} fidl' resets it")
        drive.setpoint = None
        if mode == Mode.POSD:
            self._map_rpdo3(drive, ipos.TARGET_POSITION)
        elif mode == Mode.TORQ:
            self._map_rpdo3(drive, ipos.EXTERNAL_REFERENCE)
            self._sdo(drive, ipos.EXTERNAL_REFERENCE, 0)
            self._sdo(drive, ipos.EXTERNAL_REFERENCE_TYPE, 1)
        elif mode == Mode.VEL:
            self._sdo(drive, ipos.TARGET_VELOCITY, 0)
        self._sdo(drive, ipos.MODES_OF_OPERATION, ipos.OPMODE[mode.value])
        state = drive_state(int(self._sdo(drive, ipos.STATUSWORD)))
        if state == "QUICK STOP ACTIVE" and mode == Mode.IDL:   # left by a quick stop: idle is switched on
            self._walk(drive, [(State402.CW_DISABLE_VOLTAGE, "SWITCH ON DISABLED")])
            state = "SWITCH ON DISABLED"
        if state == "SWITCH ON DISABLED":       # a drive quick-stopped while not enabled
            self._walk(drive, [(State402.CW_SHUTDOWN, "READY TO SWITCH ON")])
            state = "READY TO SWITCH ON"
        if state == "READY TO SWITCH ON":
            self._walk(drive, [(State402.CW_SWITCH_ON, "SWITCHED ON")])
        if mode == Mode.IDL:
            self._walk(drive, [(State402.CW_SWITCH_ON, "SWITCHED ON")])
        elif drive_state(int(self._sdo(drive, ipos.STATUSWORD))) != "OPERATION ENABLED":
            self._walk(drive, [(State402.CW_OPERATION_ENABLED, "OPERATION ENABLED")])
        if mode == Mode.POSD and drive.counts is not None:
            drive.setpoint = drive.counts
        drive.mode = mode

    def _map_rpdo3(self, drive: _Drive, index: int) -> None:
        rpdo = drive.node.rpdo[3]
        with self._sdo_lock:
            rpdo.clear()
            rpdo.add_variable(index)
            rpdo.trans_type = 255
            rpdo.cob_id = rpdo.predefined_cob_id
            rpdo.enabled = True
            try:
                rpdo.save()
            except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
                raise BackendError(f"drive {drive.id}: mapping RPDO3 to 0x{index:04X}: {exc}") from exc

    def _write(self, mode: Mode, values: np.ndarray, joints: list[int]) -> None:
        for value, j in zip(values, joints):
            drive = self.drives[j]
            if drive.mode != mode:
                raise BackendError(f"joint {j} ({drive.joint.name}) is in {drive.mode.value}, not {mode.value}")
            if mode == Mode.POS:
                self._sdo(drive, ipos.TARGET_POSITION, drive.units.counts(value))
                self._sdo(drive, ipos.CONTROLWORD, State402.CW_OPERATION_ENABLED | ipos.CW_NEW_SETPOINT
                          | ipos.CW_CHANGE_IMMEDIATELY)
                self._sdo(drive, ipos.CONTROLWORD, State402.CW_OPERATION_ENABLED)
            elif mode == Mode.VEL:
                self._sdo(drive, ipos.TARGET_VELOCITY, drive.units.speed(value))
            elif mode == Mode.POSD:
                drive.setpoint = drive.units.counts(value)
            elif mode == Mode.TORQ:
                drive.setpoint = drive.units.current_for_torque(value)

    def set_ref_speed(self, j: int, speed: float) -> None:
        self.check_limits(Setting.SPEED, [speed], [j])
        self._sdo(self.drives[j], ipos.PROFILE_VELOCITY, abs(self.drives[j].units.speed(speed)))

    def set_ref_acceleration(self, j: int, acceleration: float) -> None:
        self.check_limits(Setting.ACCELERATION, [acceleration], [j])
        self._sdo(self.drives[j], ipos.PROFILE_ACCELERATION, self.drives[j].units.acceleration(acceleration))

    def read(self) -> JointReading:
        """Latest TPDO3 values; a faulted drive's are `stale` once older than `heartbeat_timeout`
        (a drive off the bus: its last position is no longer where it is)."""
        now = time.time()
        with self._state_lock:
            counts = [d.counts or 0 for d in self.drives]
            stale = {j: f"no encoder reading for {now - d.stamp:.1f} s ({d.fault})" for j, d in enumerate(self.drives)
                     if d.fault and now - d.stamp > self.heartbeat_timeout}
            return JointReading(
                stale=stale,
                position=np.array([d.units.degrees(c) for d, c in zip(self.drives, counts)]),
                velocity=np.array([d.velocity for d in self.drives]),
                torque=np.array([d.units.torque(d.current) for d in self.drives]),
                modes=[d.mode for d in self.drives],
                stamp=max(d.stamp for d in self.drives),
                faults=self.faults())

    def faults(self) -> dict[int, str]:
        return {j: d.fault for j, d in enumerate(self.drives) if d.fault}

    def status(self) -> dict[str, Any]:
        """Per joint: drive id, identity read at start-up, CUI reading copied, state and registers."""
        return {"drives": {d.joint.name: {"id": d.id, **d.identity, "absolute_encoder": d.cui_id,
                                          "absolute_deg": d.absolute, "state": drive_state(d.statusword),
                                          "msr": d.msr, "mer": d.mer, "der": d.der, "fault": d.fault}
                           for d in self.drives},
                "malformed": dict(self.malformed)}

    # -- SYNC and monitoring --------------------------------------------------------------------
    def _run(self) -> None:
        """Every sync period: streamed setpoints on RPDO3, then SYNC; heartbeat check; every
        `cui_timeout` a poll of the CUIs and a check that each answered within `cui_watch`."""
        next_tick = next_poll = time.monotonic()
        judge_after = next_tick + self.heartbeat_timeout
        while not self._stop.is_set():
            for drive in self.drives:
                if drive.mode in (Mode.POSD, Mode.TORQ) and drive.setpoint is not None and not drive.fault:
                    self.network.send_message(0x400 + drive.id, struct.pack("<i", drive.setpoint))
            self.network.sync.transmit()
            tick = time.monotonic()
            if tick - next_tick > 2 * self.sync_period:
                # This process itself stalled (a loaded machine): the receive thread is behind
                # too, so stale heartbeats say nothing about the drives until it catches up.
                judge_after = tick + self.heartbeat_timeout
                next_tick = tick
            elif tick >= judge_after:
                now = time.time()
                for drive in self.drives:
                    if drive.counts is None or drive.recovering:
                        continue
                    last = drive.node.nmt.timestamp
                    if last is None or now - last > self.heartbeat_timeout:
                        self._set_fault(drive, "heartbeat lost" if last else "no heartbeat", reinit=True)
                    if (self._opened and self.cui_watch and drive.cui_id is not None
                            and tick - drive.cui_stamp > self.cui_watch):
                        self._set_fault(drive, f"absolute encoder CUI {drive.cui_id} silent for more than "
                                               f"{self.cui_watch:g} s", reinit=True)
            if self._opened and self.cui_watch and tick >= next_poll:
                next_poll = tick + self.cui_timeout
                for drive in self.drives:
                    if drive.cui_id is not None and drive.counts is not None and not drive.recovering:
                        self.network.send_message(drive.cui_id, bytes([ipos.CUI_POLL]))
            next_tick += self.sync_period
            self._stop.wait(max(0.0, next_tick - time.monotonic()))

    def close(self) -> None:
        """Quick stop, disable, NMT reset (TEO's finalize), then release the bus."""
        for drive in self.drives:
            if drive.fault is None and drive.counts is not None:
                try:
                    self._sdo(drive, ipos.CONTROLWORD, State402.CW_QUICK_STOP)
                    self._sdo(drive, ipos.CONTROLWORD, State402.CW_DISABLE_VOLTAGE)
                except BackendError as exc:
                    log.warning("closing: %s", exc)
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        if self.network.bus is not None:
            for drive in self.drives:
                drive.node.nmt.state = "RESET"
            self.network.disconnect()
