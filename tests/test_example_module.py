"""The example module of the README's "Writing a module" (modules/joint_monitor): alone on a bus fed
by hand, and inside its example app (`cgda run apps/example.yaml`) while the simulated arm moves."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest

from modules.joint_monitor.module import JointSpeed
from shared.contracts.keys import part_speed
from shared.bus import BusSettings, Node, free_endpoint
from shared.contracts import keys
from shared.contracts.board import BoardClient, JointState
from tests.support import ROOT, Bus, wait_until

pytestmark = pytest.mark.timeout(60)
MONITOR_RPC = keys.module_rpc("joint_monitor")


def test_each_state_becomes_speeds_and_a_running_peak_that_rpc_answers(bus: Bus) -> None:
    bus.spawn("-m", "modules.joint_monitor", "--name", "joint_monitor", "--part", "leftArm", name="joint_monitor")
    node = bus.node()
    monitor = node.client(MONITOR_RPC, timeout=5.0)
    reply = monitor.ask("peak")
    assert not reply.ok and reply.error == "no state on teoSim/leftArm/state yet"
    speeds: list[JointSpeed] = []
    node.subscriber(part_speed("teoSim", "leftArm"), JointSpeed, on_message=speeds.append, latched=False)
    states = node.publisher(keys.part_state("teoSim", "leftArm"), JointState, latched=False)
    assert states.wait_matching(5.0)
    expected = {0.0: (["a", "b"], [3.0, -5.0], [3.0, 5.0], [3.0, 5.0]),
                1.0: (["a", "b"], [-1.0, 7.0], [1.0, 7.0], [3.0, 7.0]),
                2.0: (["c"], [2.0], [2.0], [2.0])}        # another board: its own peak
    for stamp, (names, velocity, _, peak) in expected.items():
        state = JointState(names=names, position=np.zeros(len(names)), velocity=np.array(velocity), stamp=stamp)
        # resent until answered (each is idempotent): our subscriber may reach the monitor after the first
        assert wait_until(lambda: states.put(state) or (speeds and speeds[-1].stamp == stamp), 5.0, 0.1), stamp
        assert monitor.call("peak") == dict(zip(names, peak))
    assert {s.stamp for s in speeds} == expected.keys()
    for s in speeds:
        assert (s.names, s.speed.tolist(), s.peak.tolist()) == (expected[s.stamp][0], *expected[s.stamp][2:])
    status = monitor.call("status")
    assert status["part"] == "leftArm" and status["states"] >= len(expected)

@pytest.fixture
def example_app(tmp_path: Path) -> Iterator[Node]:
    """apps/example.yaml under the supervisor on a fresh port and namespace; a client on its router."""
    endpoint, log = free_endpoint(), tmp_path / "supervisor.out"
    settings = BusSettings(mode="client", connect=(endpoint,), listen=(), namespace=f"t{uuid.uuid4().hex[:10]}")
    with log.open("w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "modules.supervisor", str(ROOT / "apps" / "example.yaml"),
                                 "--listen", endpoint, "--namespace", settings.namespace,
                                 "--run-dir", str(tmp_path / "run")],
                                cwd=ROOT, stdout=out, stderr=subprocess.STDOUT)
    try:
        ready = wait_until(lambda: "all 3 modules ready" in log.read_text() or proc.poll() is not None, 45, 0.1)
        assert ready and proc.poll() is None, log.read_text()
        with Node("tclient", settings, presence=False) as client:
            yield client
    finally:
        proc.send_signal(signal.SIGINT)             # the supervisor stops its modules, then itself
        try:
            code = proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
    assert code == 0, log.read_text()


def test_the_example_app_reports_the_arms_speed_while_it_moves(example_app: Node) -> None:
    board = BoardClient(example_app, "teoSim", "leftArm")
    seen: dict[float, JointState] = {}
    speeds: list[JointSpeed] = []
    example_app.subscriber(keys.part_state("teoSim", "leftArm"), JointState, latched=False,
                           on_message=lambda s: seen.__setitem__(s.stamp, s))
    example_app.subscriber(part_speed("teoSim", "leftArm"), JointSpeed, latched=False, on_message=speeds.append)
    assert wait_until(lambda: len(speeds) > 10, 5.0)
    started = time.monotonic()
    board.call("set", "pos", 0, 20)
    assert wait_until(board.done, 15.0, 0.1)
    moved_for = time.monotonic() - started
    assert board.encoders()[0] == pytest.approx(20, abs=0.5)
    states, speeds = dict(seen), list(speeds)       # snapshots: the subscribers' threads go on adding
    final = speeds[-1]
    matched = [(s, states[s.stamp]) for s in speeds if s.stamp in states]
    assert len(matched) > 100                       # the whole move, ≥ 3 s of a 100 Hz stream
    for s, state in matched:                        # the derived key is the state's |velocity| …
        assert s.names == state.names and len(s.names) == 6
        np.testing.assert_array_equal(s.speed, np.abs(state.velocity))
    for before, s in zip(speeds, speeds[1:]):       # … and its peak only ever rises, to a speed seen
        assert (s.peak >= before.peak).all() and (s.peak >= s.speed).all()
    # the peak covers every speed received; the module saw every state, while this test may miss a few
    # of its samples on a busy machine (streams drop rather than block), so the peak can be one missed
    assert final.peak[0] >= max(s.speed[0] for s in speeds)
    assert final.peak[0] <= max(abs(state.velocity[0]) for state in states.values()) * 1.5
    # the move's mean speed, as a bound: the simulator's measured speed wavers on a busy machine
    assert final.peak[0] >= 0.8 * 20 / moved_for
    assert final.speed[0] < 1.0                     # arrived: still again
    monitor = example_app.client(MONITOR_RPC, timeout=5.0)
    assert monitor.call("peak") == pytest.approx(dict(zip(final.names, final.peak.tolist())), abs=1e-6)
    usage = {row[0]: row[1:] for row in monitor.call("help")}
    assert usage["peak"] == ["highest speed of each joint so far (deg/s)",
                             {"access": "read", "timeout": 2.0, "max_bytes": 65536}]
    status = monitor.call("status")
    assert status["name"] == "joint_monitor" and status["part"] == "leftArm" and status["states"] > len(matched)
