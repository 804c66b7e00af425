"""Technosoft iPOS as TEO runs it: the object dictionary both sides share and the unit conversions.

The drive emulator serves this dictionary (canopen LocalNode) and the CAN back end talks to it
(canopen RemoteNode), so a typo in an index cannot make them silently disagree. Units follow
yarp-devices' TechnosoftIposBase: counts = deg·tr·(±1)·pulses/360; speeds and accelerations in
counts per sample (1 ms) as 16.16 fixed point; current int16 = A·65520/(2·peak current);
torque = current·tr·k.

Also shared by both sides: the error-register bit meanings (0x2000 MER, 0x2002 DER, as TEO's
driver reports them) and the protocol of the UC3M CUI absolute-encoder boards beside each drive.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import canopen
from canopen.objectdictionary import (
    INTEGER8, INTEGER16, INTEGER32, UNSIGNED8, UNSIGNED16, UNSIGNED32, VISIBLE_STRING,
    ODRecord, ODVariable,
)

from shared.robot.model import Drive

# CiA 402 objects used by TEO's TechnosoftIpos driver.
CONTROLWORD, STATUSWORD = 0x6040, 0x6041
MODES_OF_OPERATION, MODES_DISPLAY = 0x6060, 0x6061
POSITION_INTERNAL, POSITION_ACTUAL, VELOCITY_ACTUAL = 0x6063, 0x6064, 0x606C
TORQUE_ACTUAL = 0x6077          # iPOS reports motor current here (drive current units)
TARGET_POSITION, SOFTWARE_LIMITS = 0x607A, 0x607D
MAX_SPEED, PROFILE_VELOCITY, PROFILE_ACCELERATION = 0x6080, 0x6081, 0x6083
INTERPOLATION_PERIOD, TARGET_VELOCITY = 0x60C2, 0x60FF
EXTERNAL_REFERENCE, EXTERNAL_REFERENCE_TYPE = 0x201C, 0x201D
SET_ACTUAL_POSITION = 0x2081
MOTION_ERROR, DETAILED_ERROR = 0x2000, 0x2002
MANUFACTURER_STATUS = 0x1002    # 32 bits: statusword in the low word, MSR in the high word
HEARTBEAT_TIME = 0x1017
CONSUMER_HEARTBEAT_TIME = 0x1016   # sub 1: master node id << 16 | consumer time (ms)

# The controller's own node id on each bus, as heartbeat producer that the drives consume (CiA 301):
# 0x7F is the highest CANopen id and free on TEO (drives 1..26, JR3 31..34, CUIs 101..126).
MASTER_NODE_ID = 0x7F
EMCY_HEARTBEAT = 0x8130            # CiA 301: life guard or heartbeat error

# Modes of operation (0x6060) for the YARP modes, as TEO's embedded-PID driver sets them.
OPMODE = {"idl": 0, "pos": 1, "vel": 3, "posd": 8, "torq": -5}

# Controlword bits beyond the CiA 402 state commands (those are canopen.profiles.p402.State402).
CW_NEW_SETPOINT, CW_CHANGE_IMMEDIATELY, CW_FAULT_RESET = 0x10, 0x20, 0x80

# TPDO timing from TEO's common-ipos.ini (tpdo1InhibitTime, tpdo1EventTimer, tpdo2InhibitTime), s.
TPDO1_INHIBIT, TPDO1_EVENT, TPDO2_INHIBIT = 0.03, 0.25, 0.03

# Motion error register (0x2000): TEO's driver treats every bit as a fault.
MER_BITS = (
    "CAN error", "short-circuit", "invalid setup data", "control error (position/speed error too big)",
    "communication error", "motor position wraps around", "positive limit switch active",
    "negative limit switch active", "over current", "I2t protection", "over temperature motor",
    "over temperature drive", "over-voltage", "under-voltage", "command error",
    "drive disabled due to enable or STO input")
MER_CAN_ERROR, MER_OVER_CURRENT = 1 << 0, 1 << 8
# Detailed error register (0x2002): warnings in TEO's driver (bit 12 is reserved).
DER_BITS = (
    "TML stack overflow", "TML stack underflow", "call to an inexistent homing routine",
    "call to an inexistent function", "UPD ignored while AXISON executed",
    "cancelable call while another cancelable function was active", "positive software limit switch active",
    "negative software limit switch active", "S-curve parameters caused an invalid profile",
    "update ignored for S-curve", "encoder broken wire", "start mode failed", "",
    "self-check error", "STO or enable circuit hardware error", "EEPROM locked")

# CUI absolute encoder (UC3M's PIC board, not CANopen; yarp-devices CuiAbsolute): commands go to
# COB-ID cui_id (= iPOS id + 100), replies come back at cui_id + offset. The reading is a
# little-endian float32 in joint degrees, negated when the CUI's `reverse` is set and wrapped
# into [-180, 180]; a byte 3 of 0xC4 is the board's known error reply.
CUI_ID_OFFSET = 100
CUI_PUSH_START, CUI_PUSH_STOP, CUI_POLL = 1, 2, 3
CUI_PUSH_DATA, CUI_ACK, CUI_POLL_REPLY = 0x80, 0x100, 0x180
CUI_PIC_ERROR = 0xC4
CUI_TIMEOUT, CUI_RETRIES = 0.25, 10      # TEO's common-cui.ini (mode "pull")


def bit_names(table: tuple[str, ...], value: int) -> list[str]:
    """Names of the set bits of a 16-bit error register."""
    return [name or f"bit {bit}" for bit, name in enumerate(table) if value >> bit & 1]


def cui_degrees(raw: float, reverse: bool) -> float:
    """CUI reading → joint degrees, as CuiAbsolute does: sign from `reverse`, wrapped to ±180."""
    if not math.isfinite(raw):
        raise ValueError(f"CUI reading {raw!r} is not a finite number")
    value = -raw if reverse else raw
    return (value + 180.0) % 360.0 - 180.0 if abs(value) > 180.0 else value


SAMPLING_PERIOD = 0.001     # s, the emulated drive's control loop (Drive.sampling_period on the master)
FIXED_16_16 = 65536.0
CURRENT_FULL_SCALE = 65520.0


def _var(name: str, index: int, sub: int, dtype: int, access: str = "rw",
         default: int | str | None = 0) -> ODVariable:
    var = ODVariable(name, index, sub)
    var.data_type, var.access_type, var.default = dtype, access, default
    var.pdo_mappable = True
    return var


def _record(name: str, index: int, members: list[tuple[str, int, str, int | str | None]]) -> ODRecord:
    """Record whose sub-index 0 is the (read-only) count of members."""
    rec = ODRecord(name, index)
    rec.add_member(_var("Highest sub-index", index, 0, UNSIGNED8, "ro", len(members)))
    for sub, (member, dtype, access, default) in enumerate(members, start=1):
        rec.add_member(_var(member, index, sub, dtype, access, default))
    return rec


def object_dictionary(node_id: int) -> canopen.ObjectDictionary:
    """The iPOS object dictionary subset TEO uses, with COB-IDs of the predefined connection set."""
    od = canopen.ObjectDictionary()
    od.node_id = node_id
    for var in (
        _var("Device type", 0x1000, 0, UNSIGNED32, "ro", 0x00020192),
        _var("Error register", 0x1001, 0, UNSIGNED8, "ro"),
        _var("Manufacturer status register", 0x1002, 0, UNSIGNED32, "ro"),
        _var("Manufacturer software version", 0x100A, 0, VISIBLE_STRING, "ro", "F514L"),
        _var("Producer heartbeat time", HEARTBEAT_TIME, 0, UNSIGNED16, "rw", 0),
        _var("Motion error register", MOTION_ERROR, 0, UNSIGNED16, "ro"),
        _var("Detailed error register", DETAILED_ERROR, 0, UNSIGNED16, "ro"),
        _var("External online reference", EXTERNAL_REFERENCE, 0, INTEGER32),
        _var("External reference type", EXTERNAL_REFERENCE_TYPE, 0, UNSIGNED16),
        _var("Set actual position", SET_ACTUAL_POSITION, 0, INTEGER32, "rw"),
        _var("Controlword", CONTROLWORD, 0, UNSIGNED16),
        _var("Statusword", STATUSWORD, 0, UNSIGNED16, "ro"),
        _var("Modes of operation", MODES_OF_OPERATION, 0, INTEGER8),
        _var("Modes of operation display", MODES_DISPLAY, 0, INTEGER8, "ro"),
        _var("Position actual internal value", POSITION_INTERNAL, 0, INTEGER32, "ro"),
        _var("Position actual value", POSITION_ACTUAL, 0, INTEGER32, "ro"),
        _var("Velocity actual value", VELOCITY_ACTUAL, 0, INTEGER32, "ro"),
        _var("Torque actual value", TORQUE_ACTUAL, 0, INTEGER16, "ro"),
        _var("Target position", TARGET_POSITION, 0, INTEGER32),
        _var("Max motor speed", MAX_SPEED, 0, UNSIGNED32, "rw", int(200 * FIXED_16_16)),
        _var("Profile velocity", PROFILE_VELOCITY, 0, UNSIGNED32, "rw", int(10 * FIXED_16_16)),
        _var("Profile acceleration", PROFILE_ACCELERATION, 0, UNSIGNED32, "rw", int(FIXED_16_16 // 10)),
        _var("Target velocity", TARGET_VELOCITY, 0, INTEGER32),
        _var("Supported drive modes", 0x6502, 0, UNSIGNED32, "ro", 0x000000E5),
    ):
        od.add_object(var)
    od.add_object(_record("Identity object", 0x1018, [
        ("Vendor-ID", UNSIGNED32, "ro", 0x000001A3), ("Product code", UNSIGNED32, "ro", 0x00203604),
        ("Revision number", UNSIGNED32, "ro", 0x00010001), ("Serial number", UNSIGNED32, "ro", node_id)]))
    od.add_object(_record("Consumer heartbeat time", CONSUMER_HEARTBEAT_TIME, [
        ("Consumer heartbeat time 1", UNSIGNED32, "rw", 0)]))
    od.add_object(_record("Software position limit", SOFTWARE_LIMITS, [
        ("Min position limit", INTEGER32, "rw", -(2**31)), ("Max position limit", INTEGER32, "rw", 2**31 - 1)]))
    od.add_object(_record("Interpolation time period", INTERPOLATION_PERIOD, [
        ("Interpolation time period value", UNSIGNED8, "rw", 1), ("Interpolation time index", INTEGER8, "rw", -3)]))
    disabled = 1 << 31
    for n in range(4):
        od.add_object(_record(f"RPDO{n + 1} communication parameter", 0x1400 + n, [
            ("COB-ID used by RPDO", UNSIGNED32, "rw", 0x200 + 0x100 * n + node_id | (disabled if n else 0)),
            ("Transmission type", UNSIGNED8, "rw", 255)]))
        od.add_object(_record(f"RPDO{n + 1} mapping parameter", 0x1600 + n,
                              [(f"Mapped object {k}", UNSIGNED32, "rw", 0) for k in range(1, 9)]))
        od.add_object(_record(f"TPDO{n + 1} communication parameter", 0x1800 + n, [
            ("COB-ID used by TPDO", UNSIGNED32, "rw", 0x180 + 0x100 * n + node_id | disabled),
            ("Transmission type", UNSIGNED8, "rw", 255), ("Inhibit time", UNSIGNED16, "rw", 0),
            ("Reserved", UNSIGNED8, "rw", 0), ("Event timer", UNSIGNED16, "rw", 0)]))
        od.add_object(_record(f"TPDO{n + 1} mapping parameter", 0x1A00 + n,
                              [(f"Mapped object {k}", UNSIGNED32, "rw", 0) for k in range(1, 9)]))
    # Mapping counts are writable (0 disables the mapping while it is rewritten).
    for index in [*range(0x1600, 0x1604), *range(0x1A00, 0x1A04)]:
        od[index][0].access_type, od[index][0].default = "rw", 0
    od[0x1600][0].default = 1                       # RPDO1 = controlword, as on the iPOS
    od[0x1600][1].default = CONTROLWORD << 16 | 16
    return od


@dataclass(frozen=True)
class DriveUnits:
    """Joint units (deg, deg/s, deg/s², N·m) to iPOS units and back, for one drive."""
    drive: Drive

    @property
    def counts_per_degree(self) -> float:
        sign = -1.0 if self.drive.reverse else 1.0
        return sign * self.drive.gear_ratio * self.drive.encoder_pulses / 360.0

    def counts(self, degrees: float) -> int:
        return int(round(degrees * self.counts_per_degree))

    def degrees(self, counts: int | float) -> float:
        return counts / self.counts_per_degree

    def speed(self, deg_per_s: float) -> int:
        """deg/s → counts/sample in 16.16 fixed point (signed; reverse applied)."""
        return int(round(deg_per_s * self.counts_per_degree * self.drive.sampling_period * FIXED_16_16))

    def degrees_per_second(self, speed_iu: int | float) -> float:
        return speed_iu / (self.counts_per_degree * self.drive.sampling_period * FIXED_16_16)

    def acceleration(self, deg_per_s2: float) -> int:
        """deg/s² → counts/sample² in 16.16 fixed point (magnitude, as the profile takes it)."""
        return int(round(abs(deg_per_s2 * self.counts_per_degree) * self.drive.sampling_period**2 * FIXED_16_16))

    def current_iu(self, amperes: float) -> int:
        return int(round(amperes * CURRENT_FULL_SCALE / (2.0 * self.drive.peak_current)))

    def amperes(self, current_iu: int | float) -> float:
        return current_iu * 2.0 * self.drive.peak_current / CURRENT_FULL_SCALE

    def torque(self, current_iu: int | float) -> float:
        """Drive current → joint torque (N·m); the reverse flag flips the sign like positions."""
        sign = -1.0 if self.drive.reverse else 1.0
        return sign * self.amperes(current_iu) * self.drive.gear_ratio * self.drive.torque_constant

    def current_for_torque(self, torque: float) -> int:
        sign = -1.0 if self.drive.reverse else 1.0
        return self.current_iu(sign * torque / (self.drive.gear_ratio * self.drive.torque_constant))

    def position_limits(self, lower: float, upper: float) -> tuple[int, int]:
        """Joint soft limits as (min, max) drive counts; reversed joints swap the ends."""
        a, b = self.counts(lower), self.counts(upper)
        return min(a, b), max(a, b)
