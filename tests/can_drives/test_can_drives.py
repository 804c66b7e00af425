"""The emulated drives as their own process (`modules.can_drives`, CAN over Zenoh) under a
controller manager in another process: every fault kind injected through the drives' RPC is
reported, stops the joint, refuses commands, cannot be recovered while it lasts and is recovered
by `fidl` once cleared; a controller SIGKILLed mid-move stops the drives (heartbeat consumer) and
its successor finds the arm where it was; canopen's own BaseNode402 drives one of them."""
from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from subprocess import Popen

import canopen
import pytest
from canopen.profiles.p402 import BaseNode402

from shared.bus import RpcClient, RpcError
from shared.can import ipos
from tests.support import Bus, wait_until

pytestmark = pytest.mark.timeout(120)

CONTROLLER = ("-m", "modules.controller_manager", "--backend", "can", "--interface", "zenoh",
              "--channel", "leftArm=leftArm", "--parts", "leftArm")
LEFT_IDS = [21, 22, 23, 24, 25, 26]


@dataclass
class Rig:
    bus: Bus
    drives: RpcClient
    controller: Popen[bytes]

    @property
    def arm(self) -> RpcClient:
        return self.bus.node().client("teoSim/leftArm/rpc", timeout=10.0)

    def drive(self, node_id: int) -> dict:
        return self.drives.call("get", "drive", node_id)

    def start_controller(self) -> None:
        self.controller = self.bus.spawn(*CONTROLLER, name="controller_manager", ready_timeout=40)


@pytest.fixture(scope="module")
def rig() -> Iterator[Rig]:
    """One drives process (both arms: the right one for BaseNode402) and one controller manager
    on the left arm, for the whole file."""
    bus = Bus()
    try:
        bus.spawn("-m", "modules.can_drives", "--parts", "leftArm", "rightArm", name="can_drives", ready_timeout=40)
        drives = bus.node().client("can_drives/rpc", timeout=10.0)
        rig = Rig(bus, drives, None)  # type: ignore[arg-type]
        rig.start_controller()
        yield rig
    finally:
        bus.close()


def standing(rig: Rig, node_id: int, window: float = 0.2) -> bool:
    """The drive's motor does not move over `window` seconds."""
    before = rig.drive(node_id)["degrees"]
    time.sleep(window)
    return abs(rig.drive(node_id)["degrees"] - before) < 1e-3


def reading_refused(arm: RpcClient) -> bool:
    """`get encs` fails (a reading the back end calls stale)."""
    try:
        arm.call("get", "encs")
    except RpcError:
        return True
    return False


# (fault kind, joint): a joint each, so one fault's aftermath never hides the next one.
KINDS = [("over-current", 0), ("heartbeat", 1), ("disconnect", 2), ("cui", 3), ("power", 4)]


@pytest.mark.parametrize(("kind", "j"), KINDS)
def test_a_fault_is_reported_stops_the_joint_and_is_recovered_by_fidl(rig: Rig, kind: str, j: int) -> None:
    arm, node_id = rig.arm, LEFT_IDS[j]
    start = arm.call("get", "encs")[j]
    assert arm.call("set", "vel", j, 2.5) == "ok"
    assert arm.call("set", "pos", j, start + 20.0) == "ok"                 # an 8 s move
    assert wait_until(lambda: abs(rig.drive(node_id)["velocity"]) > 1.0, 5.0, step=0.05)
    rig.drives.call("fault", node_id, kind)
    assert wait_until(lambda: str(j) in arm.call("get", "faults"), 5.0, step=0.05), arm.call("get", "faults")
    assert str(j) in arm.call("status")["faults"]
    # The drive stops (a disconnected one by its own heartbeat watch of the controller) and stays.
    assert wait_until(lambda: rig.drive(node_id)["velocity"] == 0.0, 5.0, step=0.05), rig.drive(node_id)
    assert standing(rig, node_id)
    stopped_at = rig.drive(node_id)["degrees"]
    assert abs(stopped_at - start) < 15.0                                  # it did not carry on to its target
    if kind in ("disconnect", "power"):                                    # its encoder is gone too
        assert wait_until(lambda: reading_refused(arm), 5.0, step=0.05)
        with pytest.raises(RpcError, match=f"no current reading of joint {j}"):
            arm.call("get", "encs")
    with pytest.raises(RpcError, match="faulted"):
        arm.call("set", "pos", j, start)
    with pytest.raises(RpcError):                                          # not while the fault lasts
        arm.call("set", "icmd", "cmod", j, "fidl")
    assert str(j) in arm.call("get", "faults")
    rig.drives.call("clear", node_id, kind)
    assert arm.call("set", "icmd", "cmod", j, "fidl") == "ok"
    assert str(j) not in arm.call("get", "faults")
    assert rig.drive(node_id)["faults"] == []
    # The joint is where the motor is (a rebooted drive's encoder was set from its CUI again) and
    # nothing commanded before the fault is carried out now.
    assert arm.call("get", "encs")[j] == pytest.approx(stopped_at, abs=0.05)
    assert arm.call("set", "icmd", "cmod", j, "pos") == "ok"
    assert standing(rig, node_id)
    assert arm.call("set", "vel", j, 40.0) == "ok"
    assert arm.call("set", "pos", j, start) == "ok"
    assert wait_until(lambda: abs(arm.call("get", "encs")[j] - start) < 0.05, 10.0, step=0.05)


def test_a_killed_controller_stops_the_drives_and_its_successor_does_not_move_the_arm(rig: Rig) -> None:
    arm = rig.arm
    assert arm.call("set", "vel", 0, 40.0) == "ok"
    assert arm.call("set", "pos", 0, 20.0) == "ok"
    assert wait_until(lambda: abs(arm.call("get", "encs")[0] - 20.0) < 0.05, 10.0, step=0.05)
    assert arm.call("set", "icmd", "cmod", 5, "vel") == "ok"
    assert arm.call("set", "vmo", 5, 5.0) == "ok"                          # a velocity move
    assert wait_until(lambda: rig.drive(26)["velocity"] > 1.0, 5.0, step=0.05)
    rig.controller.kill()
    rig.controller.wait(10)
    # The drives' heartbeat consumer stops them: no drive keeps its last velocity.
    assert wait_until(lambda: rig.drive(26)["state"] == "FAULT", 10.0, step=0.05), rig.drive(26)
    assert rig.drive(26)["velocity"] == 0.0 and standing(rig, 26)
    here = {i: rig.drive(i)["degrees"] for i in LEFT_IDS}
    assert here[21] == pytest.approx(20.0, abs=0.05)
    rig.start_controller()
    arm = rig.arm
    encs = arm.call("get", "encs")
    assert encs == pytest.approx([here[i] for i in LEFT_IDS], abs=0.05)
    assert all(standing(rig, i, 0.1) for i in (21, 26))
    faults = arm.call("get", "faults")                                     # found in FAULT: explicit recovery
    assert "in FAULT at start-up" in faults["5"]
    for j in sorted(int(k) for k in faults):
        assert arm.call("set", "icmd", "cmod", j, "fidl") == "ok"
    assert arm.call("get", "faults") == {}
    assert arm.call("set", "icmd", "cmod", 0, "pos") == "ok"
    assert arm.call("set", "pos", 0, 10.0) == "ok"
    assert wait_until(lambda: abs(arm.call("get", "encs")[0] - 10.0) < 0.05, 10.0, step=0.05), \
        (arm.call("get", "encs"), arm.call("get", "faults"), rig.drive(21))


def test_canopen_base_node_402_enables_an_emulated_drive_and_completes_a_move(rig: Rig) -> None:
    """A CiA 402 client nobody here wrote, on the right arm's bus (the controller runs the left)."""
    network = canopen.Network()
    network.NOTIFIER_CYCLE = 0.05
    network.connect(interface="zenoh", channel="teoSim/can/rightArm", session=rig.bus.node().session)
    try:
        node = BaseNode402(15, ipos.object_dictionary(15))
        node.sdo.RESPONSE_TIMEOUT, node.sdo.MAX_RETRIES = 1.0, 2   # as the CAN back end: a loaded machine
        network.add_node(node)                                     # answers an SDO later than canopen's 0.3 s
        node.nmt.state = "OPERATIONAL"
        node.setup_402_state_machine(read_pdos=False)
        node.state = "OPERATION ENABLED"
        assert node.state == "OPERATION ENABLED"
        node.op_mode = "PROFILED POSITION"
        assert node.op_mode == "PROFILED POSITION"
        target = 20_000
        node.sdo[ipos.TARGET_POSITION].raw = target
        node.controlword = 0x1F                    # enable operation + new set-point
        node.controlword = 0x0F
        assert wait_until(lambda: node.sdo[ipos.STATUSWORD].raw & 0x400 and node.sdo[ipos.POSITION_ACTUAL].raw == target,
                          10.0, step=0.05), node.sdo[ipos.POSITION_ACTUAL].raw
        assert rig.drive(15)["counts"] == target
    finally:
        network.disconnect()


def test_the_drives_rpc_names_a_wrong_drive_or_fault_and_shows_every_drive(rig: Rig) -> None:
    with pytest.raises(RpcError, match=r"no emulated drive 99; drives: \[15, 16"):
        rig.drives.call("fault", 99, "power")
    with pytest.raises(RpcError, match="unknown fault 'bogus'; kinds: over-current, heartbeat"):
        rig.drives.call("fault", 21, "bogus")
    assert set(rig.drives.call("faults")) == {"over-current", "heartbeat", "disconnect", "cui", "power"}
    status = rig.drives.call("status")
    assert status["parts"]["leftArm"]["drives"] == LEFT_IDS and status["interface"] == "zenoh"
    assert set(rig.drives.call("get", "drives")) == {str(i) for i in [*range(15, 21), *LEFT_IDS]}
