"""The control board over the CAN back end on emulated drives, over real Zenoh: TEO's way out of a
drive fault (`set icmd cmod J fidl`) from the joint vocabulary, and a whole timed trajectory."""
from __future__ import annotations

import contextlib
import threading
import uuid
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from modules.controller_manager.backends import make_backend
from modules.controller_manager.control_board import ControlBoard
from shared.can.emulated import EmulatedDrives
from shared.bus import RpcError
from shared.contracts.board import BoardClient, JointTrajectory
from tests.controller.test_can_backend import IDS, JOINTS
from tests.support import Bus, wait_until

pytestmark = pytest.mark.timeout(30)


@contextlib.contextmanager
def running_board(bus: Bus, channel: str, **options: Any) -> Iterator[ControlBoard]:
    """The left arm's control board on the CAN back end over `channel`, updated every 10 ms on a
    thread of its own, as the controller manager's loop does."""
    board = ControlBoard(bus.node("cm"), "teoSim", "leftArm",
                         make_backend("can", JOINTS, interface="virtual", channel=channel), **options)
    board.open()
    stop = threading.Event()

    def control_loop() -> None:
        while not stop.wait(0.01):
            board.update()

    loop = threading.Thread(target=control_loop)
    loop.start()
    try:
        yield board
    finally:
        stop.set()
        loop.join(timeout=2.0)
        board.close()


def test_fault_force_idle_then_position_mode_again(bus: Bus) -> None:
    channel = f"cmb-{uuid.uuid4().hex[:8]}"
    with EmulatedDrives(IDS, channel=channel) as drives:
        board = ControlBoard(bus.node("cm"), "teoSim", "leftArm",
                             make_backend("can", JOINTS, interface="virtual", channel=channel))
        board.open()
        try:
            rpc = bus.node("console").client("teoSim/leftArm/rpc", timeout=5.0)
            drives[21].inject_fault()
            assert wait_until(lambda: "0" in rpc.call("get", "faults"), 1.0)
            assert "over current" in rpc.call("get", "faults")["0"]
            with pytest.raises(RpcError, match="fidl"):
                rpc.call("set", "icmd", "cmod", 0, "pos")
            assert rpc.call("set", "icmd", "cmod", 0, "fidl") == "ok"
            assert drives[21].state == "SWITCHED ON"
            assert rpc.call("get", "faults") == {}
            assert rpc.call("get", "icmd", "cmod", 0) == "idl"
            assert rpc.call("set", "icmd", "cmod", 0, "pos") == "ok"
            assert drives[21].state == "OPERATION ENABLED"
            assert rpc.call("set", "pos", 0, 2.0) == "ok"
            assert wait_until(lambda: abs(board.backend.read().position[0] - 2.0) < 0.01, 3.0)
        finally:
            board.close()


def test_a_hermite_trajectory_on_emulated_drives_completes_at_its_last_point(bus: Bus) -> None:
    channel = f"cmt-{uuid.uuid4().hex[:8]}"
    with EmulatedDrives(IDS, channel=channel), running_board(bus, channel) as board:
        client = BoardClient(bus.node("console"), "teoSim", "leftArm")
        points = np.array([[5.0, -5.0], [10.0, -12.0]])
        result = client.execute(JointTrajectory(times=np.array([0.5, 1.0]), positions=points,
                                                velocities=np.array([[10.0, -12.0], [0.0, 0.0]])))
        assert result.status == "completed" and result.point == 1, result
        np.testing.assert_allclose(result.position, points[-1], atol=0.2)
        assert board.modes == ["pos", "pos"] and board.watchdog_trips == 0
