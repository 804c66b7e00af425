"""Pure parts: iPOS unit conversions, CUI readings, error registers, the trapezoidal profile, the CiA 402 state
machine, CAN frames as Zenoh samples."""
from __future__ import annotations

import can
import numpy as np
import pytest

from shared.can import ipos
from shared.can.emulated import next_state
from shared.can.ipos import DriveUnits
from shared.can.zenoh_bus import decode_frame, encode_frame
from shared.robot.profile import trapezoid_step
from shared.robot.model import Drive

FORWARD = DriveUnits(Drive(21, 4096, 160.0, False, 10.0, 0.0706))
REVERSED = DriveUnits(Drive(23, 4096, 100.0, True, 3.2, 0.101))


def test_positions_follow_gear_pulses_and_reverse_flag() -> None:
    assert FORWARD.counts(10.0) == round(10 * 160 * 4096 / 360) == 18204
    assert REVERSED.counts(10.0) == -round(10 * 100 * 4096 / 360)
    assert REVERSED.degrees(REVERSED.counts(-33.3)) == pytest.approx(-33.3, abs=1 / 1137)
    assert REVERSED.position_limits(-51.6, 84.1) == (REVERSED.counts(84.1), REVERSED.counts(-51.6))


def test_speed_current_and_torque_scaling() -> None:
    # 1 deg/s at 160:1 and 4096 pulses is 1820.4 counts/s = 1.82 counts per 1 ms sample, 16.16 fixed.
    assert FORWARD.speed(1.0) == round(160 * 4096 / 360 * 0.001 * 65536)
    assert REVERSED.speed(1.0) < 0
    assert FORWARD.degrees_per_second(FORWARD.speed(25.0)) == pytest.approx(25.0, rel=1e-5)
    assert FORWARD.current_iu(10.0) == 32760                       # peak current → full scale
    assert FORWARD.torque(FORWARD.current_iu(1.0)) == pytest.approx(160 * 0.0706, rel=1e-4)
    for units in (FORWARD, REVERSED):
        assert units.torque(units.current_for_torque(2.0)) == pytest.approx(2.0, abs=2e-3)


def test_trapezoid_reaches_the_target_within_speed_and_acceleration() -> None:
    pos, vel = np.zeros(2), np.zeros(2)
    target, speed, accel, dt = np.array([30.0, -5.0]), np.array([20.0, 20.0]), np.array([50.0, 50.0]), 0.01
    peak, steps = np.zeros(2), 0
    while not np.array_equal(pos, target) and steps < 1000:
        new_pos, new_vel = trapezoid_step(pos, vel, target, speed, accel, dt)
        landing = new_pos == target
        assert np.all(np.abs(new_vel - vel) <= np.where(landing, 2.0, 1.0) * accel * dt + 1e-9)
        pos, vel, steps = new_pos, new_vel, steps + 1
        peak = np.maximum(peak, np.abs(vel))
        assert np.all(np.abs(pos) <= np.abs(target) + 1e-9)         # no overshoot
    assert np.array_equal(pos, target) and np.all(vel == 0)
    assert peak[0] == pytest.approx(20.0) and np.all(peak <= speed)
    assert steps * dt == pytest.approx(30 / 20 + 20 / 50, abs=0.05)   # cruise + ramps


def test_cia402_state_machine() -> None:
    state = "SWITCH ON DISABLED"
    for word, expected in ((0x06, "READY TO SWITCH ON"), (0x07, "SWITCHED ON"), (0x0F, "OPERATION ENABLED"),
                           (0x02, "QUICK STOP ACTIVE"), (0x0F, "OPERATION ENABLED"), (0x07, "SWITCHED ON"),
                           (0x00, "SWITCH ON DISABLED")):
        state = next_state(state, word)
        assert state == expected, hex(word)
    assert next_state("SWITCH ON DISABLED", 0x0F) == "SWITCH ON DISABLED"   # no skipping states
    assert next_state("FAULT", 0x0F) == "FAULT"                             # only a fault reset leaves it


def test_cui_reading_to_joint_degrees_and_error_register_names() -> None:
    assert ipos.cui_degrees(30.0, False) == 30.0
    assert ipos.cui_degrees(340.0, False) == pytest.approx(-20.0)     # the sensor's [0, 360) wraps to ±180
    assert ipos.cui_degrees(20.0, True) == -20.0                      # reverse-mounted CUI
    assert ipos.cui_degrees(200.0, True) == pytest.approx(160.0)
    with pytest.raises(ValueError, match="finite"):
        ipos.cui_degrees(float("nan"), False)
    assert ipos.bit_names(ipos.MER_BITS, ipos.MER_OVER_CURRENT | 1) == ["CAN error", "over current"]
    assert ipos.bit_names(ipos.DER_BITS, 1 << 12) == ["bit 12"]


def test_a_trajectory_for_no_joints_is_refused_naming_the_field() -> None:
    from shared.contracts.board import JointTrajectory
    empty = JointTrajectory(times=np.array([0.5]), positions=np.zeros((1, 0)), joints=[])
    with pytest.raises(ValueError, match="joints is an empty list"):
        empty.validate("teoSim/leftArm/trajectory", dof=6)


def test_zenoh_can_frames_round_trip_and_malformed_samples_are_refused() -> None:
    sender = b"\x01" * 8
    for msg in (can.Message(arbitration_id=0x601, data=[0x40, 0x41, 0x60, 0, 0, 0, 0, 0], is_extended_id=False),
                can.Message(arbitration_id=0x1ABCDEF, data=b"", is_extended_id=True),
                can.Message(arbitration_id=0x77F, is_remote_frame=True, dlc=1, is_extended_id=False)):
        got_sender, got = decode_frame(encode_frame(sender, msg))
        assert got_sender == sender and got.equals(msg, timestamp_delta=None, check_channel=False)
    with pytest.raises(ValueError, match="shorter"):
        decode_frame(b"\x00" * 5)
    with pytest.raises(ValueError, match="data length 3 with 2"):
        decode_frame(encode_frame(sender, can.Message(arbitration_id=1, data=[1, 2, 3]))[:-1])
