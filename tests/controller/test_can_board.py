"""The control board over the CAN back end on emulated drives, over real Zenoh: TEO's way out of a
drive fault (`set icmd cmod J fidl`) from the joint vocabulary."""
from __future__ import annotations

import uuid

import pytest

from modules.controller_manager.backends import make_backend
from modules.controller_manager.control_board import ControlBoard
from modules.controller_manager.emulated_drive import EmulatedDrives
from shared.bus import RpcError
from tests.controller.test_can_backend import IDS, JOINTS
from tests.support import Bus, wait_until

pytestmark = pytest.mark.timeout(30)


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
