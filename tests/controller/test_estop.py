"""The software emergency stop on both back ends, over real Zenoh: `cgda estop` and the console's
`estop` engage and reset it; every board holds (or quick-stops), stops its trajectory, refuses
commanding words, the stream and trajectories until the reset, keeps answering read words, and a
board (re)started while it is engaged comes up engaged (from the other boards, or from its file
when every board was down)."""
from __future__ import annotations

import io
import subprocess
import sys
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from modules.console.repl import Console
from modules.controller_manager.backends import make_backend
from modules.controller_manager.control_board import ControlBoard
from shared.bus import Node, RpcError
from shared.can.emulated import EmulatedDrives
from shared.contracts.board import BoardClient, JointCommand, JointTrajectory
from shared.contracts.estop import EStop, EStopClient
from shared.robot import load_robot
from tests.controller.hw_sim import ARM, Rig
from tests.controller.test_can_backend import IDS
from tests.controller.test_can_board import running_board
from tests.support import ROOT, Bus, wait_until

pytestmark = pytest.mark.timeout(90)
ENGAGED = r"emergency stop engaged by cgda estop on .* \(pid \d+\): wall test; \w+( \w+)? are refused until it is reset"


def cgda_estop(bus: Bus, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "modules.cli", "estop", *args], env=bus.env(), cwd=ROOT,
                          capture_output=True, text=True, timeout=60)


def test_estop_on_the_sim_back_end_holds_refuses_survives_board_restarts_and_resets(bus: Bus,
                                                                                   tmp_path: Path) -> None:
    rig = Rig(bus, parts=("leftArm", "rightArm"))
    right = load_robot("teo").part("rightArm")
    latch = tmp_path / "estop.json"
    boards: list[ControlBoard] = []
    stop, serving = threading.Event(), threading.Lock()

    def board(node: Node, part: str, joints) -> ControlBoard:  # noqa: ANN001
        b = ControlBoard(node, "teoSim", part, make_backend("sim", joints, node=node, part=part), estop_file=latch)
        b.open()
        with serving:
            boards.append(b)
        return b

    def control_loop() -> None:              # the second controller manager's 100 Hz update
        while not stop.wait(0.01):
            with serving:
                for b in boards:
                    b.update()

    loop = threading.Thread(target=control_loop)
    loop.start()
    try:
        client = BoardClient(rig.client_node, "teoSim", "leftArm")
        rig.rpc.call("set", "icmd", "cmod", 3, "posd")
        pool = ThreadPoolExecutor(1)
        running = pool.submit(client.execute, JointTrajectory(times=np.array([20.0]), positions=np.array([[40.0]]),
                                                              joints=[3]))
        assert wait_until(lambda: rig.hw.positions()[3] > 3.0, 3.0)
        engaged = cgda_estop(bus, "--reason", "wall test")
        assert engaged.returncode == 0, engaged.stdout + engaged.stderr
        assert "teoSim/leftArm: estop engaged (wall test, by cgda estop on" in engaged.stdout
        stopped = running.result(timeout=5.0)
        pool.shutdown()
        assert stopped.status == "stopped" and "emergency stop: wall test" in stopped.reason, stopped
        time.sleep(0.3)
        held = rig.hw.positions()[3]
        assert held < 39.0
        time.sleep(0.4)
        assert rig.hw.positions()[3] == pytest.approx(held, abs=0.1)          # it holds
        for words in (("set", "pos", 0, 10.0), ("set", "icmd", "cmod", 0, "vel"), ("set", "vel", 0, 20.0),
                      ("set", "posd", 3, 10.0)):
            with pytest.raises(RpcError, match=ENGAGED):
                rig.rpc.call(*words)
        with pytest.raises(RpcError, match="emergency stop engaged"):
            rig.cartesian.call("movv", 0.0, 0.0, 0.01, 0.0, 0.0, 0.0)
        refused = client.execute(JointTrajectory(times=np.array([1.0]), positions=np.array([[5.0]]), joints=[0]))
        assert refused.status == "refused" and "emergency stop engaged" in refused.reason
        pub = rig.client_node.publisher("teoSim/leftArm/command", JointCommand, latched=False)
        assert pub.wait_matching(5.0)
        pub.put(JointCommand(mode="posd", values=np.array([10.0]), joints=[3]))
        assert wait_until(lambda: rig.board.rejected == 1, 2.0)
        assert len(rig.rpc.call("get", "encs")) == 6 and rig.rpc.call("set", "stos") == "ok"   # read words, stop
        status = rig.rpc.call("status")["estop"]
        assert status["engaged"] and status["reason"] == "wall test" and "cgda estop on" in status["source"]
        # the console's own word resets and engages every board under the prefix; a Cartesian motion stops
        out = io.StringIO()
        console = Console(rig.client_node.client("teoSim/leftArm/rpc"), out, out,
                          estop=EStopClient(rig.client_node, "teoSim", tool="cgda console"))
        assert console.run_script(["estop reset"]) == 0, out.getvalue()
        assert "[ok] teoSim/estop reset on leftArm" in out.getvalue()
        assert rig.cartesian.call("movv", 0.0, 0.0, 0.02, 0.0, 0.0, 0.0) == "ok"
        assert wait_until(lambda: rig.cartesian.call("stat")[0] == "ccvc", 2.0)
        assert console.run_script(["estop console test"]) == 0, out.getvalue()
        assert wait_until(lambda: rig.cartesian.call("stat")[0] == "ccnc", 2.0)
        time.sleep(0.3)
        held = rig.hw.positions()
        time.sleep(0.4)
        np.testing.assert_allclose(rig.hw.positions(), held, atol=0.1)
        # boards that start while it is engaged come up engaged: a new part, then a restarted leftArm
        manager = bus.node("cm2")
        assert board(manager, "rightArm", right.joints).estop.engaged
        rig.close_board()
        restarted = board(manager, "leftArm", ARM.joints)
        assert restarted.estop.engaged and restarted.estop.reason == "console test"
        with pytest.raises(RpcError, match="emergency stop engaged by cgda console on .*: console test"):
            restarted.command("pos", [10.0], [0])
        # every board down at once (one controller manager restarted): the file they kept latches it
        with serving:
            boards.clear()
        manager.close()
        manager = bus.node("cm3")
        restarted = board(manager, "leftArm", ARM.joints)
        assert restarted.estop.engaged and restarted.estop.reason == "console test"
        released = cgda_estop(bus, "--reset")
        assert released.returncode == 0 and "teoSim/leftArm: estop released" in released.stdout, released.stdout
        assert not restarted.estop.engaged and b'"engaged":false' in latch.read_bytes()
        restarted.command("pos", [held[0] + 5.0], [0])
        assert wait_until(lambda: rig.hw.positions()[0] > held[0] + 4.0, 5.0)
    finally:
        stop.set()
        loop.join(timeout=2.0)
        for b in boards:
            b.close()
        rig.close()


def test_estop_on_the_can_back_end_quick_stops_a_velocity_move(bus: Bus) -> None:
    channel = f"cme-{uuid.uuid4().hex[:8]}"
    with EmulatedDrives(IDS, channel=channel) as drives, running_board(bus, channel, estop_reaction="quick-stop"):
        rpc = bus.node("console").client("teoSim/leftArm/rpc", timeout=5.0)
        assert rpc.call("set", "icmd", "cmod", 0, "vel") == "ok"
        assert rpc.call("set", "icmd", "cmod", 1, "posd") == "ok"       # a quick stop leaves a drive deaf
        assert rpc.call("set", "vmo", 0, 20.0) == "ok"
        assert wait_until(lambda: drives[21].degrees > 2.0, 3.0)        # it moves
        estop = EStopClient(bus.node("operator"), "teoSim")
        assert estop.engage("bench test")["leftArm"].engaged
        assert wait_until(lambda: rpc.call("get", "icmd", "cmod", 0) == "posd", 3.0)   # held where it is
        time.sleep(0.3)
        held = drives[21].degrees
        time.sleep(0.5)
        assert drives[21].degrees == pytest.approx(held, abs=0.5)
        with pytest.raises(RpcError, match="emergency stop engaged by cgda estop .*bench test"):
            rpc.call("set", "icmd", "cmod", 0, "vel")
        assert rpc.call("status")["estop"]["reason"] == "bench test"
        assert not estop.reset()["leftArm"].engaged
        assert rpc.call("set", "icmd", "cmod", 0, "pos") == "ok"
        assert rpc.call("set", "pos", 0, 1.0) == "ok"
        assert rpc.call("set", "posd", 1, 3.0) == "ok"                  # the posd joint follows again
        assert wait_until(lambda: abs(drives[23].degrees - 3.0) < 0.3, 5.0), drives[23].degrees
        assert rpc.call("set", "icmd", "cmod", 1, "idl") == "ok"        # and an idle one is enabled after one
        assert estop.engage("again")["leftArm"].engaged and not estop.reset()["leftArm"].engaged
        assert rpc.call("set", "icmd", "cmod", 1, "pos") == "ok"
        assert rpc.call("set", "pos", 1, 1.0) == "ok"
        assert wait_until(lambda: abs(drives[23].degrees - 1.0) < 0.3, 5.0), drives[23].degrees
        late = EStop(engaged=True, reason="clock behind", source="a host whose clock is behind", stamp=1.0)
        estop._pub.put(late)                         # older than the reset it follows: obeyed all the same
        assert wait_until(lambda: (rpc.call("status")["estop"] or {}).get("engaged"), 3.0)
        assert not estop.reset()["leftArm"].engaged
