"""The contracts' typed clients against the real processes: a client needs only shared/contracts
to drive the board, the Cartesian server and the simulator, and every one of those RPC servers
answers `help` (with each command's declaration) and `status`."""
from __future__ import annotations

import numpy as np
import pytest

from shared.contracts import keys
from shared.contracts.board import BoardClient, Mode
from shared.contracts.cartesian import IDLE, CartesianClient
from shared.contracts.sim import SceneState, SimClient
from tests.support import Bus, wait_until

pytestmark = pytest.mark.timeout(120)


def test_typed_clients_drive_board_cartesian_server_and_simulator(bus: Bus) -> None:
    bus.spawn("-m", "modules.dart_sim", "--scene", "paint_wall", "--no-camera", name="dart_sim", ready_timeout=40)
    bus.spawn("-m", "modules.controller_manager", "--parts", "rightArm", name="controller_manager",
              ready_timeout=40)
    node = bus.node()
    board, cart = BoardClient(node, "teoSim", "rightArm"), CartesianClient(node, "teoSim", "rightArm")
    sim = SimClient(node, keys.sim_rpc("teoSim"))

    for key in (keys.part_rpc("teoSim", "rightArm"), keys.cartesian_rpc("teoSim", "rightArm"),
                keys.sim_rpc("teoSim")):
        client = node.client(key, timeout=5.0)
        rows = {usage: declared for usage, _, declared in client.call("help")}
        assert rows["help"]["access"] == rows["status"]["access"] == "read", key
        assert isinstance(client.call("status"), dict), key
    board_rows = {u: d for u, _, d in node.client(keys.part_rpc("teoSim", "rightArm")).call("help")}
    assert board_rows["get encs"]["access"] == "read" and board_rows["set pos J V"]["access"] == "command"
    assert {u: d for u, _, d in node.client(keys.cartesian_rpc("teoSim", "rightArm")).call("help")}[
        "wait [T]"]["timeout"] == 600.0

    assert board.axes() == 6 and board.modes() == [Mode.POS] * 6
    board.call("set", "vels", [40.0] * 6)
    board.move([-20.0, 10.0, 0.0, 30.0, 0.0, 0.0])
    assert wait_until(board.done, 10.0, step=0.1)
    np.testing.assert_allclose(board.encoders(), [-20.0, 10.0, 0.0, 30.0, 0.0, 0.0], atol=0.3)

    state, pose = cart.stat()
    assert state == IDLE and pose.shape == (6,)
    np.testing.assert_allclose(cart.inv(pose), board.encoders(), atol=0.5)   # IK of where it is
    target = pose + np.array([0.0, 0.0, 0.02, 0.0, 0.0, 0.0])
    cart.movj(target)
    cart.wait(20.0)
    np.testing.assert_allclose(cart.stat()[1][:3], target[:3], atol=0.005)

    scene = sim.scene()
    assert isinstance(scene, SceneState) and scene.squares == 16 and "marker" in scene.objects
    assert scene.held == {"marker": "rightArm"}
    here, _ = sim.pose("marker")
    np.testing.assert_allclose(scene.position("marker"), here, atol=0.01)
    with pytest.raises(KeyError, match="no object 'nothing'"):
        scene.position("nothing")
    before = scene.time
    sim.reset()
    assert sim.scene().time < before                  # the world starts again (the board then holds its target)
