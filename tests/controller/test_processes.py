"""The controller manager as a process: on the dart_sim process, and on in-process emulated CAN
drives; a console in yet another process drives the arm and reads its encoders, the planner's
Performer sends it a whole trajectory, and the simulator is killed and started again under it."""
from __future__ import annotations

import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from modules.cgda_planner.features import FeatureMap
from modules.cgda_planner.performance import PerformanceError, Performer
from shared.bus import RpcError
from shared.robot import load_robot
from tests.support import ROOT, Bus, wait_until

pytestmark = pytest.mark.timeout(90)


def console(bus: Bus, target: str, *commands: str) -> subprocess.CompletedProcess[str]:
    argv = [sys.executable, "-m", "modules.console", "console", target, "--timeout", "10"]
    for c in commands:
        argv += ["-c", c]
    return subprocess.run(argv, env=bus.env(), cwd=ROOT, capture_output=True, text=True, timeout=60)


def test_remote_console_drives_the_simulated_arm(bus: Bus) -> None:
    sim = bus.spawn("-m", "modules.dart_sim", "--scene", "paint_wall", "--no-camera", name="dart_sim",
                    ready_timeout=40)
    manager = bus.spawn("-m", "modules.controller_manager", "--parts", "leftArm", name="controller_manager",
                        ready_timeout=40)
    moved = console(bus, "teoSim/leftArm", "set vels (40 40 40 40 40 40)", "set accs (200 200 200 200 200 200)",
                    "set pos 3 25")
    assert moved.returncode == 0, moved.stdout + moved.stderr
    client = bus.node().client("teoSim/leftArm/rpc", timeout=5.0)
    assert wait_until(lambda: client.call("get", "dons"), 10.0, step=0.1)
    encs = console(bus, "teoSim/leftArm", "get encs")
    assert encs.returncode == 0, encs.stdout + encs.stderr
    assert "25" in encs.stdout or "24.9" in encs.stdout, encs.stdout
    assert client.call("get", "encs")[3] == pytest.approx(25.0, abs=0.3)
    refused = console(bus, "teoSim/leftArm", "set pos 0 200")
    assert refused.returncode == 1 and "outside" in refused.stdout + refused.stderr
    # the same processes perform a planner's winner as one trajectory (no command stream), and a
    # cancelled performance stops the arm where it is
    arm = load_robot("teo").part("leftArm")
    performer = Performer(bus.node("planner"), "leftArm", [0, 3], arm.lower, arm.upper,
                          np.array([j.max_velocity for j in arm.joints]), FeatureMap(["X", "Y", "Z"]),
                          segment=0.3, hold=0.5)
    winner = np.array([[10.0, 10.0], [20.0, 25.0]])
    done = performer.perform(np.zeros(6), winner, threading.Event())
    np.testing.assert_allclose(done.joints[:, [0, 3]], winner, atol=0.25)
    assert done.measured.shape == (2, 3) and done.camera is None            # --no-camera: no tracker
    cancel, running = threading.Event(), threading.Event()

    def cancel_once_it_runs() -> None:           # the premise: a trajectory was running when cancelled
        if wait_until(lambda: client.call("status")["trajectory"] is not None, 20.0, step=0.05):
            running.set()
        cancel.set()

    threading.Thread(target=cancel_once_it_runs, daemon=True).start()
    with pytest.raises(PerformanceError, match="cancelled"):
        performer.perform(np.zeros(6), winner, cancel)
    assert running.is_set()
    status = client.call("status")
    assert status["trajectory"] is None and status["watchdog_trips"] == 0
    assert client.call("get", "encs")[3] < 20.0
    # the simulator killed: the part faults, fails readings and refuses commands with the reason;
    # started again, it stays faulted until fidl and nothing sent meanwhile runs
    sim.kill()
    sim.wait()
    try:
        client.call("set", "pos", 0, 20.0)          # before the loss is known, or refused: it must never run
    except RpcError:
        pass
    assert wait_until(lambda: len(client.call("get", "faults")) == 6, 5.0, step=0.05)
    with pytest.raises(RpcError, match="no current reading of joint 0 .*no hardware state"):
        client.call("get", "encs")
    with pytest.raises(RpcError, match=r"joint 0 \(FrontalLeftShoulder\) is faulted: no hardware state"):
        client.call("set", "pos", 0, 20.0)
    bus.spawn("-m", "modules.dart_sim", "--scene", "paint_wall", "--no-camera", name="dart_sim", ready_timeout=40)
    assert wait_until(lambda: "no fault on joints" in bus.output(manager), 10.0, step=0.1)
    time.sleep(1.0)
    assert abs(client.call("get", "encs")[0]) < 1.0        # the new world's zero: set pos 0 20 never ran
    assert len(client.call("get", "faults")) == 6
    log = bus.output(manager)
    assert log.count("faulted (no hardware state") == 1 and log.count("no fault on joints") == 1, log
    for j in range(6):
        assert client.call("set", "icmd", "cmod", j, "fidl") == "ok"
        assert client.call("set", "icmd", "cmod", j, "pos") == "ok"
    assert client.call("get", "faults") == {}
    assert client.call("set", "pos", 0, 5.0) == "ok"
    assert wait_until(lambda: abs(client.call("get", "encs")[0] - 5.0) < 0.5, 10.0, step=0.1)


def test_controller_manager_on_emulated_can_drives(bus: Bus) -> None:
    bus.spawn("-m", "modules.controller_manager", "--backend", "can", "--emulate", "--parts", "leftArm",
              name="controller_manager", ready_timeout=40)
    client = bus.node().client("teoSim/leftArm/rpc", timeout=5.0)
    client.call("set", "vels", [40.0] * 6)
    client.call("set", "accs", [400.0] * 6)
    assert client.call("set", "pos", 2, -20.0) == "ok"          # joint 2 (id 23) is reversed
    assert wait_until(lambda: client.call("get", "dons"), 5.0, step=0.05)
    assert client.call("get", "encs")[2] == pytest.approx(-20.0, abs=0.01)
    assert client.call("set", "icmd", "cmod", 0, "posd") == "ok"
    assert client.call("get", "icmd", "cmds")[0] == "posd"
    cart = bus.node().client("teoSim/leftArm/CartesianControl/rpc", timeout=10.0)
    assert cart.call("stat")[0] == "ccnc"
