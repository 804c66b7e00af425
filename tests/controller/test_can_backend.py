"""CAN back end against emulated iPOS drives on python-can's virtual bus (no Zenoh needed)."""
from __future__ import annotations

import dataclasses
import struct
import time
import uuid
from collections.abc import Iterator

import can
import pytest

from shared.can import ipos
from modules.controller_manager.backends import BackendError, FaultError, LimitError, make_backend
from shared.contracts.board import Mode
from modules.controller_manager.backends.can import CanBackend
from shared.can.emulated import EmulatedDrives
from shared.robot.model import Drive, Joint
from tests.support import wait_until

pytestmark = pytest.mark.timeout(30)

# Left-arm joints 0 and 2 of TEO: id 23 has the reverse flag and an HD-100 gearbox.
JOINTS = (
    Joint("FrontalLeftShoulder", -96.8, 113.2, 50.0, Drive(21, 4096, 160.0, False, 10.0, 0.0706)),
    Joint("AxialLeftShoulder", -51.6, 84.1, 50.0, Drive(23, 4096, 100.0, True, 10.0, 0.0533)),
)
IDS = [j.drive.can_id for j in JOINTS]


@pytest.fixture
def channel() -> str:
    return f"cm-{uuid.uuid4().hex[:8]}"


@pytest.fixture
def drives(channel: str) -> Iterator[EmulatedDrives]:
    with EmulatedDrives(IDS, channel=channel) as emulated:
        yield emulated


@pytest.fixture
def sniffer(channel: str) -> Iterator[can.BusABC]:
    bus = can.Bus(interface="virtual", channel=channel)
    yield bus
    bus.shutdown()


@pytest.fixture
def backend(drives: EmulatedDrives, channel: str) -> Iterator[CanBackend]:
    b = make_backend("can", JOINTS, interface="virtual", channel=channel, ref_speed=50.0,
                     ref_acceleration=1000.0)
    assert isinstance(b, CanBackend)
    with b:
        yield b


def frames(bus: can.BusABC, duration: float = 0.3) -> list[can.Message]:
    """Everything seen on the bus for `duration` seconds (SYNC keeps it busy, so no idle wait)."""
    out, deadline = [], time.monotonic() + duration
    while (left := deadline - time.monotonic()) > 0:
        if (msg := bus.recv(left)) is not None:
            out.append(msg)
    return out


def sdo_downloads(msgs: list[can.Message], node_id: int, index: int, sub: int | None = None) -> list[bytes]:
    """Data of expedited SDO downloads to `index` (and `sub`, if given) of node `node_id` seen on the bus."""
    return [bytes(m.data[4:]) for m in msgs
            if m.arbitration_id == 0x600 + node_id and m.data[0] & 0xE0 == 0x20
            and struct.unpack_from("<H", m.data, 1)[0] == index and (sub is None or m.data[3] == sub)]


def u32(data: bytes) -> int:
    return struct.unpack_from("<I", data)[0]


def test_start_up_reaches_operation_enabled(backend: CanBackend, drives: EmulatedDrives) -> None:
    for node_id in IDS:
        drive = drives[node_id]
        assert drive.state == "OPERATION ENABLED"
        assert drive.node.nmt.state == "OPERATIONAL"
        assert drive.mode == ipos.OPMODE["pos"]
    assert backend.faults() == {}
    # The reversed joint's software limits are swapped into drive counts.
    units = ipos.DriveUnits(JOINTS[1].drive)
    lo, hi = drives[23]._get(ipos.SOFTWARE_LIMITS, 1), drives[23]._get(ipos.SOFTWARE_LIMITS, 2)
    assert (lo, hi) == (units.counts(84.1), units.counts(-51.6))


def test_mode_change_writes_6060(backend: CanBackend, drives: EmulatedDrives, sniffer: can.BusABC) -> None:
    frames(sniffer, 0.05)
    for mode, code in (("posd", 8), ("torq", -5), ("vel", 3), ("pos", 1)):
        backend.set_mode(0, Mode(mode))
        written = sdo_downloads(frames(sniffer, 0.05), 21, ipos.MODES_OF_OPERATION)
        assert written and struct.unpack_from("<b", written[-1])[0] == code, mode
        assert drives[21].mode == code
        assert backend.read().modes[0] == Mode(mode)


def test_position_command_gives_encoder_counts_and_degrees(backend: CanBackend, drives: EmulatedDrives) -> None:
    backend.write(Mode.POS, [10.0, 10.0])
    expected = {21: round(10.0 * 160 * 4096 / 360), 23: -round(10.0 * 100 * 4096 / 360)}
    assert wait_until(lambda: all(drives[i].position == expected[i] for i in IDS), 3.0), \
        [drives[i].position for i in IDS]
    assert wait_until(lambda: all(abs(p - 10.0) < 1e-3 for p in backend.read().position), 1.0)
    reading = backend.read()
    assert reading.position == pytest.approx([10.0, 10.0], abs=1e-3)


def test_streamed_positions_and_torque(backend: CanBackend, drives: EmulatedDrives) -> None:
    backend.set_mode(1, Mode.POSD)
    backend.write(Mode.POSD, [-5.0], joints=[1])
    assert wait_until(lambda: abs(backend.read().position[1] + 5.0) < 1e-2, 2.0), backend.read().position
    # The drive's shaft ends exactly on the setpoint (TPDO3 may show it a few counts before).
    assert wait_until(lambda: drives[23].position == ipos.DriveUnits(JOINTS[1].drive).counts(-5.0), 1.0), \
        drives[23].position
    backend.set_mode(0, Mode.TORQ)
    backend.write(Mode.TORQ, [2.0], joints=[0])
    units = ipos.DriveUnits(JOINTS[0].drive)
    assert wait_until(lambda: drives[21].current == units.current_for_torque(2.0), 1.0)
    assert wait_until(lambda: abs(backend.read().torque[0] - 2.0) < 0.01, 1.0), backend.read().torque


def test_out_of_limit_command_is_refused_before_the_bus(backend: CanBackend, sniffer: can.BusABC) -> None:
    frames(sniffer, 0.05)
    with pytest.raises(LimitError, match="FrontalLeftShoulder"):
        backend.write(Mode.POS, [200.0], joints=[0])
    with pytest.raises(LimitError):
        backend.write(Mode.POS, [float("nan"), 0.0])
    assert sdo_downloads(frames(sniffer, 0.05), 21, ipos.TARGET_POSITION) == []


def test_lost_heartbeat_quick_stops_the_drive_and_fidl_resets_and_reinitialises_it(
        backend: CanBackend, drives: EmulatedDrives) -> None:
    backend.set_ref_speed(1, 5.0)
    backend.write(Mode.POS, [-40.0], joints=[1])
    assert wait_until(lambda: drives[23].velocity != 0.0, 2.0)
    drives[23].stop_heartbeat()
    assert wait_until(lambda: 1 in backend.faults(), 2.0)
    assert "heartbeat" in backend.faults()[1]
    assert wait_until(lambda: drives[23].state == "QUICK STOP ACTIVE", 1.0), drives[23].state
    stopped = round(drives[23].position)
    assert drives[23].velocity == 0.0
    with pytest.raises(FaultError, match="heartbeat"):
        backend.write(Mode.POS, [1.0], joints=[1])
    backend.write(Mode.POS, [1.0], joints=[0])        # the healthy drive still obeys
    assert 0 not in backend.faults()
    with pytest.raises(BackendError, match="no heartbeat after its initialisation"):
        backend.set_mode(1, Mode.IDL)                  # reset and initialised, but still silent
    assert 1 in backend.faults()
    drives.clear(23, "heartbeat")
    backend.set_mode(1, Mode.IDL)                      # NMT reset node, initialisation, idle
    assert backend.faults() == {} and drives[23].state == "SWITCHED ON"
    assert drives[23].position == stopped              # the last position (no CUI here) copied back
    backend.set_mode(1, Mode.POS)
    time.sleep(0.2)
    assert drives[23].position == stopped              # the target from before the fault is gone
    backend.write(Mode.POS, [-2.0], joints=[1])
    assert wait_until(lambda: abs(backend.read().position[1] + 2.0) < 1e-2, 3.0), backend.read().position


def test_quick_stop_stops_the_drive_and_a_position_command_enables_it_again(
        backend: CanBackend, drives: EmulatedDrives) -> None:
    backend.write(Mode.POS, [60.0, 0.0])
    assert wait_until(lambda: drives[21].velocity != 0.0, 2.0)
    backend.quick_stop([0])
    assert wait_until(lambda: drives[21].state == "QUICK STOP ACTIVE", 1.0), drives[21].state
    assert drives[21].velocity == 0.0
    here = backend.read().position[0]
    backend.write(Mode.POS, [here], joints=[0])       # how the board holds a stopped joint
    assert drives[21].state == "OPERATION ENABLED"
    assert backend.faults() == {}


def test_the_drives_consume_the_controllers_heartbeat_and_stop_without_it(
        backend: CanBackend, drives: EmulatedDrives) -> None:
    assert drives[21]._get(ipos.CONSUMER_HEARTBEAT_TIME, 1) == ipos.MASTER_NODE_ID << 16 | 1000
    backend.set_mode(0, Mode.VEL)
    backend.write(Mode.VEL, [5.0], joints=[0])
    assert wait_until(lambda: drives[21].velocity > 0.0, 2.0)
    backend.network.bus.stop_all_periodic_tasks()     # the controller's heartbeat stops, as if it died
    assert wait_until(lambda: drives[21].state == "FAULT", 3.0), drives[21].state
    assert drives[21].velocity == 0.0 and drives[21].mer & ipos.MER_CAN_ERROR
    assert wait_until(lambda: "EMCY 0x8130" in backend.faults().get(0, ""), 1.0), backend.faults()


def test_drive_fault_is_reported(backend: CanBackend, drives: EmulatedDrives) -> None:
    drives[21].inject_fault()
    assert wait_until(lambda: 0 in backend.faults(), 1.0)
    with pytest.raises(FaultError):
        backend.write(Mode.POS, [1.0, 1.0])


def test_malformed_frames_are_ignored_and_counted(backend: CanBackend, sniffer: can.BusABC) -> None:
    before = backend.read().position.copy()
    sniffer.send(can.Message(arbitration_id=0x380 + 21, data=[1, 2, 3], is_extended_id=False))
    sniffer.send(can.Message(arbitration_id=0x180 + 23, data=[], is_extended_id=False))
    assert wait_until(lambda: backend.malformed["TPDO3"] == 1 and backend.malformed["TPDO1"] == 1, 1.0)
    assert backend.read().position == pytest.approx(before, abs=1e-6)
    assert backend.faults() == {}


# The same joints with their CUI absolute encoders (ids 121 and 123), as in TEO's robot file.
WITH_CUI = tuple(Joint(j.name, j.lower, j.upper, j.max_velocity,
                       dataclasses.replace(j.drive, absolute_encoder_id=j.drive.can_id + 100)) for j in JOINTS)


def test_start_up_copies_the_absolute_encoder(channel: str, sniffer: can.BusABC) -> None:
    # CUIs on both joints, mounted reversed on the reversed joint as on TEO (id123-cui.ini).
    with EmulatedDrives(IDS, channel=channel, absolute={21: 30.0, 23: -20.0}, cui_reverse=[23]) as drives:
        assert drives.cuis[23].raw == pytest.approx(20.0)         # what the sensor itself sends
        with make_backend("can", WITH_CUI, interface="virtual", channel=channel) as backend:
            msgs = frames(sniffer, 0.05)
            assert backend.read().position == pytest.approx([30.0, -20.0], abs=1e-3)
            for node_id, degrees, joint in ((21, 30.0, WITH_CUI[0]), (23, -20.0, WITH_CUI[1])):
                counts = ipos.DriveUnits(joint.drive).counts(degrees)
                assert drives[node_id].position == counts
                assert drives.cuis[node_id].polls >= 1
            status = backend.status()["drives"]
            assert status["AxialLeftShoulder"]["absolute_deg"] == pytest.approx(-20.0, abs=1e-4)
            assert status["FrontalLeftShoulder"].items() >= {"firmware": "F514L", "product_code": 0x00203604,
                                                             "serial": 21, "state": "OPERATION ENABLED"}.items()
    polls = [m for m in msgs if m.arbitration_id == 123]
    assert polls and all(bytes(m.data) == bytes([ipos.CUI_POLL]) for m in polls)
    copies = [struct.unpack("<i", d)[0] for d in sdo_downloads(msgs, 23, ipos.SET_ACTUAL_POSITION)]
    assert copies == [ipos.DriveUnits(WITH_CUI[1].drive).counts(-20.0)] == [round(20.0 * 100 * 4096 / 360)]


def test_silent_absolute_encoder_fails_start_up_naming_the_joint(channel: str) -> None:
    with EmulatedDrives(IDS, channel=channel, silent_cui=[23]) as drives:
        backend = make_backend("can", WITH_CUI, interface="virtual", channel=channel, cui_timeout=0.02, cui_retries=3)
        started = time.monotonic()
        with pytest.raises(BackendError, match=r"AxialLeftShoulder.*CUI 123.*3 polls"):
            backend.open()
        assert time.monotonic() - started < 2.0
        assert drives[23].state == "SWITCH ON DISABLED"          # never enabled without its position


def test_tpdo1_and_tpdo2_mapped_as_on_teo(drives: EmulatedDrives, channel: str, sniffer: can.BusABC) -> None:
    with make_backend("can", JOINTS, interface="virtual", channel=channel):
        msgs = frames(sniffer, 0.3)
    for node_id in IDS:
        def written(index: int, sub: int) -> list[int]:
            return [u32(d) for d in sdo_downloads(msgs, node_id, index, sub)]  # noqa: B023
        assert written(0x1A00, 1)[-1] == 0x1002_0020                 # 0x1002, 32 bits
        assert written(0x1A00, 2)[-1] == 0x6061_0008                 # modes of operation display
        assert written(0x1A01, 1)[-1] == 0x2000_0010                 # motion error register
        assert written(0x1A01, 2)[-1] == 0x2002_0010                 # detailed error register
        assert written(0x1800, 3)[-1] & 0xFFFF == 300                # inhibit 30 ms (100 µs units)
        assert written(0x1800, 5)[-1] & 0xFFFF == 250                # event timer 250 ms
        assert written(0x1801, 3)[-1] & 0xFFFF == 300
        assert written(0x1801, 5) == []                              # no event timer on TPDO2
        tpdo1 = [m for m in msgs if m.arbitration_id == 0x180 + node_id]
        assert tpdo1 and len(tpdo1[-1].data) == 5
        statusword, msr, mode = struct.unpack("<HHb", tpdo1[-1].data)
        assert statusword & 0x6F == 0x27 and msr & 1 and mode == 1   # OPERATION ENABLED, set up, pos


def test_tpdo1_event_timer_repeats_the_status(backend: CanBackend, sniffer: can.BusABC) -> None:
    msgs = frames(sniffer, 0.6)
    assert len([m for m in msgs if m.arbitration_id == 0x180 + 21]) >= 2      # every 250 ms, no change


def test_error_register_fault_then_reset_to_operation_enabled(backend: CanBackend, drives: EmulatedDrives) -> None:
    drives[21].inject_fault(code=0, mer=1 << 9)                    # I2t, reported by TPDO2 only
    assert wait_until(lambda: "I2t protection" in backend.faults().get(0, ""), 1.0), backend.faults()
    assert backend.status()["drives"]["FrontalLeftShoulder"]["mer"] == 1 << 9
    with pytest.raises(FaultError, match="idl"):
        backend.set_mode(0, Mode.POS)
    backend.set_mode(0, Mode.IDL)                                   # fault reset, as TEO's force idle
    assert drives[21].state == "SWITCHED ON" and drives[21].mer == 0
    assert backend.faults() == {}
    backend.set_mode(0, Mode.POS)
    assert drives[21].state == "OPERATION ENABLED"
    backend.write(Mode.POS, [5.0, 0.0])
    assert wait_until(lambda: abs(backend.read().position[0] - 5.0) < 1e-2, 3.0), backend.read().position
    assert backend.faults() == {}


def test_an_emulated_motor_advances_with_time_not_with_bus_accesses(drives: EmulatedDrives) -> None:
    drive = drives[21]
    drive._set(ipos.TARGET_VELOCITY, ipos.DriveUnits(JOINTS[0].drive).speed(10.0))
    drive._mode, drive.state = ipos.OPMODE["vel"], "OPERATION ENABLED"     # as the master would leave it
    time.sleep(0.5)                                                         # nobody on the bus
    assert drive.degrees > 2.0, drive.degrees
