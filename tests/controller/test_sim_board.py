"""Control board (streams, watchdog, whole trajectories) and Cartesian control on the sim back end, over real
Zenoh and a real DART world."""
from __future__ import annotations

import logging
import time
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np
import pytest

from modules.controller_manager.backends import JointReading
from modules.controller_manager.control_board import Controller
from shared.bus import RpcError
from shared.contracts.board import (BoardClient, JointCommand, JointState, JointTrajectory, TrajectoryProgress,
                                    TrajectoryResult)
from shared.robot import fk, load_robot, matrix_to_pose
from tests.controller.hw_sim import Rig
from tests.support import wait_until

pytestmark = pytest.mark.timeout(60)
ARM = load_robot("teo").part("leftArm")


def test_pos_move_reaches_target_and_reports_done(rig: Rig) -> None:
    rig.rpc.call("set", "vels", [40.0] * 6)
    rig.rpc.call("set", "accs", [200.0] * 6)
    assert rig.rpc.call("set", "pos", 0, 20.0) == "ok"
    assert wait_until(lambda: rig.rpc.call("get", "dons"), 5.0)
    assert rig.rpc.call("get", "encs")[0] == pytest.approx(20.0, abs=0.3)
    assert rig.rpc.call("get", "icmd", "cmds") == ["pos"] * 6


def test_beyond_limit_is_refused_and_never_reaches_hardware(rig: Rig) -> None:
    with pytest.raises(RpcError, match=r"outside \[-96.8, 113.2\]"):
        rig.rpc.call("set", "pos", 0, 200.0)
    assert rig.rpc.call("get", "llim", 0) == [-96.8, 113.2]
    rig.rpc.call("set", "icmd", "cmod", 1, "posd")
    pub = rig.client_node.publisher("teoSim/leftArm/command", JointCommand, latched=False)
    assert pub.wait_matching(5.0)
    for _ in range(5):
        pub.put(JointCommand(mode="posd", values=np.array([300.0]), joints=[1]))
        time.sleep(0.01)
    assert wait_until(lambda: rig.board.rejected == 5, 2.0)
    time.sleep(0.1)
    sent = rig.hw_values("pos")
    assert sent.size > 0 and np.all(sent <= ARM.upper.max()) and np.all(sent >= ARM.lower.min())
    assert abs(rig.hw.positions()[0]) < 1.0 and abs(rig.hw.positions()[1]) < 1.0


def test_watchdog_holds_position_when_stream_stops(rig: Rig) -> None:
    rig.rpc.call("set", "icmd", "cmod", 3, "vel")
    pub = rig.client_node.publisher("teoSim/leftArm/command", JointCommand, latched=False)
    assert pub.wait_matching(5.0)
    for _ in range(15):
        pub.put(JointCommand(mode="vel", values=np.array([20.0]), joints=[3]))
        time.sleep(0.02)
    assert rig.hw.positions()[3] > 2.0                   # it was moving
    assert wait_until(lambda: rig.board.watchdog_trips == 1, 1.0)
    assert rig.rpc.call("get", "icmd", "cmod", 3) == "posd"
    time.sleep(0.2)               # the hold target is the last state the board read: the arm may be a period past it
    held = rig.hw.positions()[3]
    time.sleep(0.4)
    assert rig.hw.positions()[3] == pytest.approx(held, abs=0.5)


def test_controller_torque_is_added_to_torq_references(rig: Rig) -> None:
    class Bias(Controller):
        name = "bias"

        def torques(self, reading: JointReading) -> np.ndarray:
            return np.full(len(reading.position), 0.5)

    rig.board.add_controller(Bias())
    rig.rpc.call("set", "icmd", "cmod", 5, "torq")
    rig.rpc.call("set", "torq", "ref", 5, 1.0)
    assert wait_until(lambda: any(c.mode == "torq" and c.joints == [5] and c.values[0] == pytest.approx(1.5)
                                  for _, c in list(rig.hw.setpoints)), 2.0)
    with pytest.raises(RpcError, match="N·m beyond"):
        rig.rpc.call("set", "torq", "ref", 5, 1e6)


def test_state_stream_and_movj_within_5mm(rig: Rig) -> None:
    states: list[JointState] = []
    rig.client_node.subscriber("teoSim/leftArm/state", JointState, on_message=states.append)
    q_goal = np.array([20.0, 15.0, 10.0, 30.0, 5.0, 10.0])
    goal = matrix_to_pose(fk(ARM, q_goal))
    rig.cartesian.call("set", "cptd", 1.0)
    assert rig.cartesian.call("movj", *goal.tolist()) == "ok"
    assert rig.cartesian.call("stat")[0] == "ccjc"
    assert rig.cartesian.call("wait", 15.0) == "ok"
    reached = fk(ARM, rig.hw.positions())[:3, 3]
    assert np.linalg.norm(reached - goal[:3]) < 0.005
    stat = rig.cartesian.call("stat")
    assert stat[0] == "ccnc" and np.linalg.norm(np.array(stat[1:4]) - goal[:3]) < 0.005
    assert len(states) > 50                               # 100 Hz stream during the move
    last = states[-1]
    assert last.names == [j.name for j in ARM.joints] and last.mode == ["pos"] * 6
    with pytest.raises(RpcError, match="out of reach"):
        rig.cartesian.call("movj", 2.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_movl_follows_a_line_and_movv_stops(rig: Rig) -> None:
    rig.rpc.call("set", "vels", [40.0] * 6)
    rig.rpc.call("set", "accs", [400.0] * 6)
    start_q = [10.0, 10.0, 0.0, 40.0, 0.0, 10.0]
    rig.rpc.call("set", "poss", start_q)
    assert wait_until(lambda: rig.rpc.call("get", "dons"), 5.0)
    start = np.array(rig.cartesian.call("stat")[1:7])
    goal = start + np.array([0.0, 0.0, 0.03, 0.0, 0.0, 0.0])
    rig.cartesian.call("set", "cptd", 0.5)
    assert rig.cartesian.call("movl", *goal.tolist()) == "ok"
    off_line = []
    while rig.cartesian.call("stat")[0] == "cclc":
        p = fk(ARM, rig.hw.positions())[:3, 3]
        off_line.append(np.linalg.norm(p[:2] - start[:2]))      # the line is vertical
        time.sleep(0.05)
    assert rig.cartesian.call("wait", 5.0) == "ok"
    time.sleep(0.3)
    assert np.linalg.norm(fk(ARM, rig.hw.positions())[:3, 3] - goal[:3]) < 0.005
    assert off_line and max(off_line) < 0.01
    assert rig.rpc.call("get", "icmd", "cmds") == ["posd"] * 6
    rig.cartesian.call("movv", 0.0, 0.0, -0.02, 0.0, 0.0, 0.0)
    time.sleep(0.5)
    assert rig.cartesian.call("stat")[0] == "ccvc"
    rig.cartesian.call("stop")
    time.sleep(0.2)
    z = fk(ARM, rig.hw.positions())[2, 3]
    assert z < goal[2] - 0.003                                   # it moved down, then
    time.sleep(0.3)
    assert fk(ARM, rig.hw.positions())[2, 3] == pytest.approx(z, abs=0.002)   # it holds


# -- whole timed trajectories: run in the board's loop, no client stream ---------------------------------
def _execute_in_background(client: BoardClient, trajectory: JointTrajectory) -> Future[TrajectoryResult]:
    """The request blocks until the trajectory ends: the test acts on the board meanwhile."""
    pool = ThreadPoolExecutor(1)
    future = pool.submit(client.execute, trajectory)
    pool.shutdown(wait=False)
    return future


def test_trajectory_runs_in_the_board_loop_and_holds_its_last_point(rig: Rig, caplog) -> None:
    caplog.set_level(logging.WARNING, logger="modules.controller_manager.control_board")
    progress: list[TrajectoryProgress] = []
    rig.client_node.subscriber("teoSim/leftArm/state", JointState,
                               on_message=lambda s: s.trajectory and progress.append(s.trajectory))
    client = BoardClient(rig.client_node, "teoSim", "leftArm")
    points = np.array([[10.0, 5.0, 15.0], [20.0, 10.0, 30.0], [20.0, 10.0, 30.0]])
    result = client.execute(JointTrajectory(times=np.array([0.6, 1.0, 1.3]), positions=points, joints=[0, 1, 3],
                                            id="t1"))
    assert result.status == "completed" and result.point == 2 and result.id == "t1", result
    np.testing.assert_allclose(rig.hw.positions()[[0, 1, 3]], points[-1], atol=0.2)
    seen = sorted({p.point for p in progress if p.id == "t1"})
    assert seen[0] == -1 and {0, 1} <= set(seen) and all(p.points == 3 and p.joints == [0, 1, 3] for p in progress)
    # linear between points: no servo setpoint past the last point
    assert rig.hw_values("pos").max() <= 30.0 + 1e-9
    assert rig.board.watchdog_trips == 0 and "silent" not in caplog.text
    # the joints are given back their pos mode, holding the last point; set pos works as before
    assert rig.rpc.call("get", "icmd", "cmds") == ["pos"] * 6
    assert wait_until(lambda: rig.rpc.call("get", "dons"), 2.0)
    time.sleep(0.2)
    np.testing.assert_allclose(rig.hw.positions()[[0, 1, 3]], points[-1], atol=0.2)
    rig.rpc.call("set", "vels", [40.0] * 6)
    rig.rpc.call("set", "accs", [400.0] * 6)
    assert rig.rpc.call("set", "pos", 0, 5.0) == "ok"
    assert wait_until(lambda: rig.rpc.call("get", "dons"), 5.0)
    assert rig.hw.positions()[0] == pytest.approx(5.0, abs=0.3)


def test_a_trajectory_beyond_a_limit_nan_or_too_fast_is_refused_and_nothing_moves(rig: Rig) -> None:
    client = BoardClient(rig.client_node, "teoSim", "leftArm")
    before, sent = rig.hw.positions(), len(rig.hw.setpoints)
    beyond = client.execute(JointTrajectory(times=np.array([1.0, 2.0]), positions=np.array([[10.0], [80.0]]),
                                            joints=[1]))
    assert beyond.status == "refused" and "point 1: joint 1 (SagittalLeftShoulder) at 80 deg, outside" in beyond.reason
    fast = client.execute(JointTrajectory(times=np.array([0.5, 0.6]), positions=np.array([[10.0], [20.0]]),
                                          joints=[3]))
    assert fast.status == "refused" and "point 1: joint 3 (FrontalLeftElbow) would need 100 deg/s" in fast.reason
    assert "max velocity 50 deg/s" in fast.reason and "nothing moved" in fast.reason
    with pytest.raises(ValueError, match=r"positions\[1\] joint 0 is not a finite number"):
        client.execute(JointTrajectory(times=np.array([1.0, 2.0]), positions=np.array([[1.0], [np.nan]]), joints=[0]))
    nan = rig.client_node.request("teoSim/leftArm/trajectory",         # past the client's own check
                                  JointTrajectory(times=np.array([1.0]), positions=np.array([[np.nan]]), joints=[0]),
                                  TrajectoryResult)
    assert nan.status == "refused" and "leftArm/trajectory: positions[0] joint 0 is not a finite number" in nan.reason
    many = rig.client_node.request("teoSim/leftArm/trajectory", JointTrajectory(
        times=np.arange(1.0, 10_002.0), positions=np.zeros((10_001, 1)), joints=[0]), TrajectoryResult)
    assert many.status == "refused" and "times must be 1 to 10000 numbers" in many.reason
    rig.rpc.call("set", "icmd", "cmod", 4, "vel")
    idle = client.execute(JointTrajectory(times=np.array([1.0]), positions=np.array([[1.0]]), joints=[4]))
    assert idle.status == "refused" and "in vel mode" in idle.reason
    held = [np.abs(np.asarray(c.values) - before[c.joints]).max()
            for _, c in rig.hw.setpoints[sent:] if c.mode == "pos"]
    assert held and max(held) < 0.05                                  # the pos servo kept being told: stay
    np.testing.assert_allclose(rig.hw.positions(), before, atol=0.05)
    assert rig.rpc.call("get", "icmd", "cmds") == ["pos"] * 4 + ["vel", "pos"]


def test_stop_or_another_command_ends_a_trajectory_where_it_is(rig: Rig) -> None:
    client = BoardClient(rig.client_node, "teoSim", "leftArm")
    rig.rpc.call("set", "icmd", "cmod", 3, "posd")
    long = JointTrajectory(times=np.array([0.5, 1.0, 3.0]), positions=np.array([[5.0], [10.0], [40.0]]), joints=[3])
    running = _execute_in_background(client, long)
    assert wait_until(lambda: rig.hw.positions()[3] > 11.0, 3.0)
    assert rig.rpc.call("set", "stos") == "ok"
    stopped = running.result(timeout=5.0)
    assert stopped.status == "stopped" and stopped.point == 1 and "stopped by stop" in stopped.reason
    assert 10.0 < stopped.position[3] < 20.0          # the board's last reading: a period behind the world
    time.sleep(0.3)
    held = rig.hw.positions()[3]     # posd holds its reference: the servo's lag (≤ `lead`) ahead of the reply
    assert stopped.position[3] - 0.1 <= held <= stopped.position[3] + rig.board.lead
    time.sleep(0.3)
    assert rig.hw.positions()[3] == pytest.approx(held, abs=0.05)
    assert rig.rpc.call("get", "icmd", "cmod", 3) == "posd"           # its mode given back
    # a streamed command to one of its joints takes over, and the stream's watchdog works as before
    running = _execute_in_background(client, long)
    assert wait_until(lambda: rig.board.status()["trajectory"] is not None, 2.0)
    pub = rig.client_node.publisher("teoSim/leftArm/command", JointCommand, latched=False)
    assert pub.wait_matching(5.0)
    pub.put(JointCommand(mode="posd", values=np.array([held]), joints=[3]))
    taken = running.result(timeout=5.0)
    assert taken.status == "stopped" and "a posd command to joints [3]" in taken.reason
    assert wait_until(lambda: rig.board.watchdog_trips == 1, 1.0)
