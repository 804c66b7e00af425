"""`cgda pub`, `cgda echo` and `cgda hz` between real processes: a command published from the
command line moves a module's joints, echo shows its state stream, bad samples do not stop echo,
and hz measures a pub stream."""
from __future__ import annotations

import json
import signal
import subprocess
import sys

import msgspec
import pytest
import zenoh

from tests.support import ROOT, Bus, wait_until

pytestmark = pytest.mark.timeout(60)

TOOLS = ("-m", "modules.console")


def run(bus: Bus, *argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *TOOLS, *argv], env=bus.env(), cwd=ROOT, capture_output=True,
                          text=True, timeout=30)


def test_pub_moves_a_module_and_echo_shows_its_state(bus: Bus) -> None:
    bus.spawn("tests/console/toy_arm.py", "--prefix", "toySim", name="toy_arm")
    arm = bus.node().client("toySim/toyArm/rpc")

    r = run(bus, "pub", "toySim/toyArm/command", "cgda.JointCommand", "mode=pos", "values=(10 20 0 0 0 -5)",
            "--once")
    assert r.returncode == 0 and r.stdout.startswith("publishing cgda.JointCommand/1 on toySim/toyArm/command")
    assert "nobody subscribes" not in r.stderr
    assert wait_until(lambda: arm.call("get", "encs") == [10, 20, 0, 0, 0, -5], 5), arm.call("get", "encs")

    r = run(bus, "pub", "toySim/toyArm/command", "cgda.JointCommand", "mode=pos", "values=(1 nan 0 0 0 0)",
            "--once")
    assert r.returncode == 2 and "field 'values': non-finite number" in r.stderr and "publishing" not in r.stdout

    r = run(bus, "echo", "toySim/toyArm/state", "--count", "2", "--json")
    records = [json.loads(line) for line in r.stdout.splitlines()]
    assert r.returncode == 0 and len(records) == 2, r.stderr
    assert records[0]["schema"] == "cgda.JointState/1" and records[0]["source"] == "toy_arm"
    assert records[1]["value"]["position"] == [10, 20, 0, 0, 0, -5] and records[1]["seq"] > records[0]["seq"]

    r = run(bus, "echo", "toySim/toyArm/state", "-n", "1")
    assert r.returncode == 0 and r.stdout.startswith("--- toySim/toyArm/state  cgda.JointState/1  #")
    assert "position: [10. 20.  0.  0.  0. -5.]  float64[6]" in r.stdout


def test_echo_reports_bad_samples_and_goes_on(bus: Bus) -> None:
    echo = bus.spawn(*TOOLS, "echo", "t/raw", "--count", "2")
    session = bus.node().session
    pub = session.declare_publisher("t/raw")
    assert wait_until(lambda: pub.matching_status.matching, 15), "echo did not subscribe"
    pub.put(b"\x81\xa4mode\xa3pos", encoding=zenoh.Encoding("application/msgpack;cgda.JointCommand/1"))
    pub.put(msgspec.msgpack.encode({"gain": 2.5}), encoding=zenoh.Encoding("application/msgpack;other.Gain/3"))
    pub.put(b"hello there", encoding=zenoh.Encoding("text/plain"))
    out = bus.output(echo, wait=15)
    assert echo.returncode == 0, out
    assert "cgda echo: bad sample: t/raw: cgda.JointCommand/1: Object missing required field `values`" in out
    assert "--- t/raw  other.Gain/3\ngain: 2.5" in out and "hello there" in out


def test_hz_measures_a_pub_stream(bus: Bus) -> None:
    pub = bus.spawn(*TOOLS, "pub", "t/beat", "cgda.Event", "kind=beat", "source=test", "--rate", "20")
    hz = bus.spawn(*TOOLS, "hz", "t/beat", "--window", "2")
    assert wait_until(lambda: bus.output(hz).count("average rate:") >= 2, 20), f"hz: {bus.output(hz)}"
    for proc in (hz, pub):
        proc.send_signal(signal.SIGINT)
    rest = bus.output(hz, wait=10) + bus.output(pub, wait=10)
    lines = bus.output(hz).splitlines()
    rates = [float(line.split(":")[1]) for line in lines if line.startswith("average rate:")]
    assert hz.returncode == 0 and pub.returncode == 0 and "Traceback" not in rest, rest
    assert all(12 < r < 28 for r in rates), lines     # a 20 Hz stream on a busy 2-core machine
    assert any(line.startswith("\tmin: ") and "std dev:" in line for line in lines)
