"""The simulator as a process on a real Zenoh bus: hardware keys, sim RPC, camera, rollouts."""
import subprocess
import sys
import time
from contextlib import contextmanager
from typing import Iterator

import numpy as np
import pytest

from shared.sim.camera import DepthCamera
from shared.contracts.sim import SceneState
from shared.contracts.rollouts import RolloutReply, RolloutRequest, spread_rollouts
from shared.scene import load_scene
from shared.sim.world import SimWorld
from shared.bus import RpcError
from shared.robot import load_robot
from shared.contracts.board import JointCommand, JointState
from shared.contracts.camera import Image
from tests.support import Bus, wait_until


@contextmanager
def busy_process() -> Iterator[None]:
    """A process spinning one core for the duration, ended by its pid."""
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        yield
    finally:
        hog.kill()
        hog.wait()


@pytest.mark.timeout(90)
def test_simulator_process_end_to_end(bus: Bus) -> None:
    bus.spawn("-m", "modules.dart_sim", "--name", "sim_a", name="sim_a", ready_timeout=30)
    bus.spawn("-m", "modules.rollout_worker", "--name", "sim_b", name="sim_b", ready_timeout=30)
    node = bus.node()
    state = node.subscriber("teoSim/hw/rightArm/state", JointState)
    rgb = node.subscriber("teoSim/xtion/rgb", Image, depth=64)
    depth = node.subscriber("teoSim/xtion/depth", Image, depth=4)
    scene = node.subscriber("teoSim/scene/state", SceneState)
    sim, status = node.client("teoSim/sim/rpc", timeout=5), node.client("sim_a/rpc", timeout=5)
    assert wait_until(lambda: state.latest() is not None, 10)

    # a position setpoint moves the arm; bad ones are refused, counted, and move nothing
    setpoint = node.publisher("teoSim/hw/rightArm/setpoint", JointCommand, latched=False)
    assert setpoint.wait_matching(5)
    setpoint.put(JointCommand(mode="pos", values=np.array([-20.0]), joints=[0]))
    assert wait_until(lambda: abs(state.latest().position[0] + 20) < 0.5, 10)
    # one at a time, each until it is counted (sent again after 2 s: a burst beside the camera's
    # megabyte frames once lost two of these)
    def refused(pub, cmd: JointCommand, part: str, n: int) -> None:
        for _ in range(3):
            pub.put(cmd)
            if wait_until(lambda: status.call("status")["rejected"].get(part, 0) >= n, 2, step=0.05):
                return

    for n, bad in enumerate((JointCommand(mode="pos", values=np.array([np.nan]), joints=[0]),
                             JointCommand(mode="pos", values=np.array([500.0]), joints=[0]),
                             JointCommand(mode="pos", values=np.zeros(3))), start=1):
        refused(setpoint, bad, "rightArm", n)
    stray = node.publisher("teoSim/hw/leftLeg/setpoint", JointCommand, latched=False)
    stray.wait_matching(5)
    refused(stray, JointCommand(mode="pos", values=np.zeros(6)), "unknown part", 1)
    want = {"leftArm": 0, "rightArm": 3, "unknown part": 1}
    assert wait_until(lambda: status.call("status")["rejected"] == want, 10), status.call("status")["rejected"]
    time.sleep(0.2)
    assert abs(state.latest().position[0] + 20) < 0.5 and state.latest().names[0] == "FrontalRightShoulder"

    # sim RPC
    assert sim.call("detach", "marker") == "ok"
    assert sim.call("set", "pose", "marker", 0.5, 0.0, 0.4) == "ok"
    np.testing.assert_allclose(sim.call("get", "pose", "marker")[:3], [0.5, 0.0, 0.4])
    for words in (("attach", "marker", "leftLeg"), ("get", "pose", "ghost"), ("step", 10)):
        with pytest.raises(RpcError):
            sim.call(*words)
    assert sim.call("pause") == "paused"
    t = sim.call("step", 100)
    assert abs(sim.call("step", 100) - t - 0.1) < 1e-9
    assert sim.call("run") == "running"
    assert sim.call("scene")["squares"] == 16
    scene_spec = load_scene("paint_wall")
    expected = DepthCamera(scene_spec.camera, SimWorld(load_robot("teo"), scene_spec).camera_mount()).pose
    np.testing.assert_allclose(sim.call("camera"), expected, atol=1e-9)      # a tracker's extrinsics
    assert wait_until(lambda: scene.latest() is not None and scene.latest().squares == 16, 5)

    # the camera keeps publishing while the arm moves and another process keeps a core busy: a behaviour
    # bound (25 Hz failed on an idle 2-core machine with the previous code too, and with a busy process per
    # core beside the test it publishes 9-10 Hz); its frame rate is benchmarks/sim_rtf.py's
    assert wait_until(lambda: rgb.latest() is not None and depth.latest() is not None, 10)
    setpoint.put(JointCommand(mode="pos", values=np.array([-60.0, -20.0, 0, 60.0, 0, 0])))
    with busy_process():
        while rgb.next(timeout=0) is not None:       # drain what queued before the window
            pass
        n0, t0 = status.call("status")["frames"], time.monotonic()
        received = 0
        while time.monotonic() - t0 < 2.0:
            received += rgb.next(timeout=0.1) is not None
        elapsed = time.monotonic() - t0
        published = (status.call("status")["frames"] - n0) / elapsed
    assert published >= 5, f"camera published at {published:.1f} Hz"
    assert received / elapsed >= 4, f"received {received / elapsed:.1f} frames/s"   # and they arrive
    assert wait_until(lambda: np.abs(state.latest().position - [-60, -20, 0, 60, 0, 0]).max() < 0.5, 5)
    frame, d = rgb.latest(), depth.latest()
    assert frame.data.shape == (480, 640, 3) and d.encoding == "mono16" and d.data.dtype == np.uint16

    # rollouts: the direct key, and a batch spread over both simulators
    pts = np.random.default_rng(0).uniform(-20, 20, (8, 5, 3))
    req = RolloutRequest(part="rightArm", joints=[0, 1, 3], points=pts, substeps=4)
    direct = node.request("teoSim/rollout", req, RolloutReply, timeout=10)
    assert direct.workers == ["sim_a"]
    each = {key: node.request(key, req, RolloutReply, timeout=10)
            for key in ("teoSim/rollout/sim_a", "teoSim/rollout/sim_b")}
    spread = spread_rollouts(node, req)
    assert sorted(spread.workers) == ["teoSim/rollout/sim_a", "teoSim/rollout/sim_b"]
    assert spread.xyz.shape == (8, 5, 3)
    for chunk, worker in zip(np.array_split(np.arange(8), 2), spread.workers):   # each half as its worker sees it
        np.testing.assert_allclose(spread.xyz[chunk], each[worker].xyz[chunk], atol=1e-6)
    with pytest.raises(RpcError, match="outside"):
        node.request("teoSim/rollout", RolloutRequest(part="rightArm", joints=[0], points=np.full((1, 1, 1), 400.0)),
                     RolloutReply, timeout=10)
