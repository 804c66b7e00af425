"""The controller manager as a process: on the dart_sim process, and on in-process emulated CAN
drives; a console in yet another process drives the arm and reads its encoders."""
from __future__ import annotations

import subprocess
import sys

import pytest

from tests.support import ROOT, Bus, wait_until

pytestmark = pytest.mark.timeout(90)


def console(bus: Bus, target: str, *commands: str) -> subprocess.CompletedProcess[str]:
    argv = [sys.executable, "-m", "modules.console", "console", target, "--timeout", "10"]
    for c in commands:
        argv += ["-c", c]
    return subprocess.run(argv, env=bus.env(), cwd=ROOT, capture_output=True, text=True, timeout=60)


def test_remote_console_drives_the_simulated_arm(bus: Bus) -> None:
    bus.spawn("-m", "modules.dart_sim", "--scene", "paint_wall", "--no-camera", name="dart_sim", ready_timeout=40)
    bus.spawn("-m", "modules.controller_manager", "--parts", "leftArm", name="controller_manager", ready_timeout=40)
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
