"""A python-can interface over Zenoh: `can.Bus(interface="zenoh", channel="teo/can/leftArm")`.

Every frame sent on a channel is one Zenoh sample on the key of that name (reliable, express,
in order per sender), so emulated drives in one process and a controller in another share a CAN
bus across processes and hosts. It lives in the app's Zenoh network: a test's fresh namespace
isolates its bus like every other key, and the access control of a secure profile protects it
like any other key. canopen takes it as any python-can bus (`Network.connect(interface="zenoh",
channel=…, session=…)`).

Wire format of a sample: 8 bytes identifying the sending bus instance (its own frames are dropped
unless `receive_own_messages`), then `<IBB` arbitration id, flags (bit 0 extended id, bit 1
remote frame, bit 2 error frame), data length, then the data. Samples that do not parse are
dropped and counted in `malformed`. The receive time is the frame's timestamp (time.time(), as
SocketCAN's), since the heartbeat watch compares it with the wall clock.
"""
from __future__ import annotations

import logging
import os
import queue
import struct
import time
from typing import Any

import can
import zenoh

from shared.bus.keys import validate_key
from shared.bus.settings import BusSettings, open_session

log = logging.getLogger(__name__)

HEADER = struct.Struct("<8sIBB")
EXTENDED, REMOTE, ERROR = 0x1, 0x2, 0x4
RECEIVE_QUEUE = 10_000       # frames; a reader this far behind loses the oldest, as a full CAN FIFO does


def encode_frame(sender: bytes, msg: can.Message) -> bytes:
    flags = (EXTENDED if msg.is_extended_id else 0) | (REMOTE if msg.is_remote_frame else 0) | (
        ERROR if msg.is_error_frame else 0)
    return HEADER.pack(sender, msg.arbitration_id, flags, msg.dlc) + bytes(msg.data)


def decode_frame(payload: bytes) -> tuple[bytes, can.Message]:
    """The sender and the frame of a sample; ValueError if it is not one."""
    if len(payload) < HEADER.size:
        raise ValueError(f"{len(payload)} bytes, shorter than a frame header")
    sender, can_id, flags, dlc = HEADER.unpack_from(payload)
    data = payload[HEADER.size:]
    if dlc > 8 or (len(data) != dlc and not flags & REMOTE):
        raise ValueError(f"data length {dlc} with {len(data)} data bytes")
    return sender, can.Message(timestamp=time.time(), arbitration_id=can_id, is_extended_id=bool(flags & EXTENDED),
                               is_remote_frame=bool(flags & REMOTE), is_error_frame=bool(flags & ERROR),
                               dlc=dlc, data=data)


class ZenohBus(can.BusABC):
    """One CAN channel as a Zenoh key. `session`: the module's own session (its namespace and
    security apply); without one, a session of its own from the CGDA_* environment."""

    def __init__(self, channel: str, session: zenoh.Session | None = None, receive_own_messages: bool = False,
                 can_filters: can.typechecking.CanFilters | None = None, **kwargs: Any) -> None:
        self.key = validate_key(str(channel), "CAN channel key")
        self._own_session = session is None
        self.session = open_session(BusSettings.from_env()) if session is None else session
        self.sender = os.urandom(8)
        self.receive_own = receive_own_messages
        self.malformed = 0
        self._queue: queue.Queue[can.Message] = queue.Queue(RECEIVE_QUEUE)
        self._pub = self.session.declare_publisher(self.key, express=True,
                                                   congestion_control=zenoh.CongestionControl.BLOCK)
        self._sub = self.session.declare_subscriber(self.key, self._on_sample)
        self.channel_info = f"zenoh key {self.key}"
        super().__init__(channel=channel, can_filters=can_filters, **kwargs)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        """On Zenoh's thread: parse and queue, nothing more."""
        try:
            sender, msg = decode_frame(sample.payload.to_bytes())
        except ValueError as exc:
            self.malformed += 1
            if self.malformed in (1, 10, 100, 1000):
                log.warning("%s: sample that is no CAN frame (%s) dropped; %d so far", self.key, exc, self.malformed)
            return
        if sender == self.sender and not self.receive_own:
            return
        msg.channel = self.key
        try:
            self._queue.put_nowait(msg)
        except queue.Full:
            self._queue.get_nowait()
            self._queue.put_nowait(msg)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        try:
            return self._queue.get(timeout=timeout), False
        except queue.Empty:
            return None, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._pub.put(encode_frame(self.sender, msg))

    def shutdown(self) -> None:
        if self._is_shutdown:
            return
        super().shutdown()
        self._sub.undeclare()
        self._pub.undeclare()
        if self._own_session:
            self.session.close()
