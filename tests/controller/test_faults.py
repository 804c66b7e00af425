"""Bad references and lost hardware on the sim back end, over real Zenoh and a real DART world: one
check refuses every non-finite or out-of-range value on every path, the state stream never stops,
and a lost simulator faults the part until an explicit `fidl`, with nothing sent meanwhile run later."""
from __future__ import annotations

import logging
import time

import numpy as np
import pytest

from modules.controller_manager.backends import JointReading
from modules.controller_manager.control_board import Controller
from shared.bus import RpcError
from shared.contracts.board import BoardClient, JointCommand, JointState, JointTrajectory
from tests.controller.hw_sim import Rig
from tests.support import wait_until

pytestmark = pytest.mark.timeout(60)
BOARD_LOG = "modules.controller_manager.control_board"


def test_non_finite_or_out_of_range_references_are_refused_and_the_state_stream_goes_on(rig: Rig) -> None:
    states: list[JointState] = []
    rig.client_node.subscriber("teoSim/leftArm/state", JointState, on_message=states.append)
    rig.rpc.call("set", "icmd", "cmod", 0, "torq")
    with pytest.raises(RpcError, match=r"joint 0 \(FrontalLeftShoulder\): torq nan is not a finite number"):
        rig.rpc.call("set", "torq", "ref", 0, float("nan"))
    with pytest.raises(RpcError, match=r"joint 0 \(FrontalLeftShoulder\): ref acceleration 1e\+12 deg/s² "
                                       r"outside \(0, 1000\]"):
        rig.rpc.call("set", "acc", 0, 1e12)
    with pytest.raises(RpcError, match=r"ref speed nan is not a finite number"):
        rig.rpc.call("set", "vel", 2, float("nan"))
    with pytest.raises(RpcError, match=r"joint 2 .*ref speed 60 deg/s outside \(0, 50\]"):
        rig.rpc.call("set", "vels", [10.0, 10.0, 60.0, 10.0, 10.0, 10.0])
    with pytest.raises(RpcError, match=r"joint 1 .*pos -inf is not a finite number"):
        rig.rpc.call("set", "pos", 1, float("-inf"))
    rig.rpc.call("set", "icmd", "cmod", 3, "vel")
    with pytest.raises(RpcError, match=r"joint 3 .*vel nan is not a finite number"):
        rig.rpc.call("set", "vmo", 3, float("nan"))
    rig.rpc.call("set", "icmd", "cmod", 4, "posd")
    pub = rig.client_node.publisher("teoSim/leftArm/command", JointCommand, latched=False)
    assert pub.wait_matching(5.0)
    for bad in (float("nan"), float("inf"), 500.0):
        pub.put(JointCommand(mode="posd", values=np.array([bad]), joints=[4]))
    assert wait_until(lambda: rig.board.rejected == 3, 2.0)

    class Broken(Controller):          # a controller whose torque goes NaN: its joints hold (posd)
        name = "broken"

        def torques(self, reading: JointReading) -> np.ndarray:
            return np.full(len(reading.position), np.nan)

    rig.board.add_controller(Broken())
    assert wait_until(lambda: rig.rpc.call("get", "icmd", "cmod", 0) == "posd", 2.0)
    assert rig.board.rejected == 4
    seen = len(states)
    time.sleep(1.0)
    assert len(states) - seen > 30               # 100 Hz, whatever the references did (loaded machine: > 30)
    sent = [np.asarray(c.values, float) for _, c in list(rig.hw.setpoints)]
    assert sent and all(np.isfinite(v).all() for v in sent)       # nothing non-finite reached the hardware
    assert np.isfinite(rig.hw.positions()).all() and abs(rig.hw.positions()[4]) < 1.0


def test_lost_hardware_faults_the_part_until_fidl_and_nothing_sent_meanwhile_runs_later(rig: Rig, caplog) -> None:
    caplog.set_level(logging.INFO, logger=BOARD_LOG)
    client = BoardClient(rig.client_node, "teoSim", "leftArm")
    rig.rpc.call("set", "vels", [20.0] * 6)
    before = rig.hw.positions()
    rig.hw.lose()                                                  # the simulator killed
    try:
        rig.rpc.call("set", "pos", 0, 20.0)      # before the loss is known, or refused: either way it must not run
    except RpcError:
        pass
    assert wait_until(lambda: len(rig.rpc.call("get", "faults")) == 6, 3.0)
    assert "no hardware state on teoSim/hw/leftArm/state" in rig.rpc.call("get", "faults")["0"]
    with pytest.raises(RpcError, match=r"no current reading of joint 0 \(FrontalLeftShoulder\): no hardware state"):
        rig.rpc.call("get", "encs")
    with pytest.raises(RpcError, match=r"joint 0 \(FrontalLeftShoulder\) is faulted: no hardware state.*fidl"):
        rig.rpc.call("set", "pos", 0, 20.0)
    with pytest.raises(RpcError, match="is faulted"):
        rig.rpc.call("set", "icmd", "cmod", 1, "posd")
    refused = client.execute(JointTrajectory(times=np.array([1.0]), positions=np.array([[5.0]]), joints=[1]))
    assert refused.status == "refused" and "faulted" in refused.reason
    assert rig.board.status()["faults"][5].startswith("no hardware state")
    rig.hw.restore()                                               # the simulator back
    assert wait_until(lambda: "no fault on joints" in caplog.text, 3.0)
    time.sleep(1.0)
    np.testing.assert_allclose(rig.hw.positions(), before, atol=1.0)   # set pos 0 20 never ran
    assert len(rig.rpc.call("get", "faults")) == 6                 # latched until fidl
    with pytest.raises(RpcError, match="is faulted"):
        rig.rpc.call("set", "pos", 0, 20.0)
    assert len(rig.rpc.call("get", "encs")) == 6                   # current readings again
    lines = [r.getMessage() for r in caplog.records if r.name == BOARD_LOG]
    assert sum("faulted (no hardware state" in line for line in lines) == 1
    assert sum("no fault on joints" in line for line in lines) == 1
    for j in range(6):
        assert rig.rpc.call("set", "icmd", "cmod", j, "fidl") == "ok"
        assert rig.rpc.call("set", "icmd", "cmod", j, "pos") == "ok"
    assert rig.rpc.call("get", "faults") == {}
    assert sum("recovered by fidl" in r.getMessage() for r in caplog.records) == 6
    rig.rpc.call("set", "accs", [200.0] * 6)
    here = rig.hw.positions()[0]
    assert rig.rpc.call("set", "pos", 0, here + 5.0) == "ok"
    assert wait_until(lambda: rig.rpc.call("get", "dons"), 5.0)
    assert rig.hw.positions()[0] == pytest.approx(here + 5.0, abs=0.3)
