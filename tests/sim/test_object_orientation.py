"""Object orientation in the simulator: `set pose OBJ x y z [roll pitch yaw]` in the world and over
RPC, and the camera drawing the turned object where the tracker measures its angle."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from modules.camera_tracker.config import load_config
from modules.camera_tracker.tracker import Tracker
from shared.sim.camera import DepthCamera
from shared.scene import load_scene
from shared.sim.world import CommandError, SimWorld
from shared.scripted import turned_about_view
from shared.bus import RpcError
from tests.support import Bus

ROOT = Path(__file__).resolve().parents[2]
DEMOS = ROOT / "modules" / "demonstrator" / "scenes" / "demos.yaml"


@pytest.fixture(scope="module")
def demos_world(teo) -> SimWorld:
    return SimWorld(teo, load_scene(DEMOS))


def test_set_pose_turns_an_object_and_the_three_value_form_keeps_its_orientation(demos_world: SimWorld) -> None:
    w = demos_world
    w.set_pose("bar", [0.6, -0.1, 0.4], [10.0, -20.0, 30.0])
    np.testing.assert_allclose(w.orientation("bar"), [10.0, -20.0, 30.0], atol=1e-9)
    want = Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_matrix()
    (prim,) = [p for p in w.primitives() if p.kind == "box" and np.allclose(p.size, [0.02, 0.16, 0.04])]
    np.testing.assert_allclose(prim.pose[:3, :3], want, atol=1e-12)          # what the camera is given
    np.testing.assert_allclose(prim.pose[:3, 3], [0.6, -0.1, 0.4])
    w.set_pose("bar", [0.65, -0.2, 0.45])
    np.testing.assert_allclose(w.pose("bar"), [0.65, -0.2, 0.45])
    np.testing.assert_allclose(w.orientation("bar"), [10.0, -20.0, 30.0], atol=1e-9)
    w.reset()
    np.testing.assert_allclose(w.orientation("bar"), 0.0, atol=1e-12)        # as the scene places it
    np.testing.assert_allclose(w.pose("bar"), [0.66, -0.2, 0.42])


@pytest.mark.parametrize("rpy", [[np.nan, 0, 0], [0, 0], [0, 0, 0, 0], [0, np.inf, 0]])
def test_a_bad_orientation_is_refused_and_moves_nothing(demos_world: SimWorld, rpy: list[float]) -> None:
    w = demos_world
    w.reset()
    with pytest.raises(CommandError, match="set pose bar: roll pitch yaw"):
        w.set_pose("bar", [0.5, 0.0, 0.5], rpy)
    np.testing.assert_allclose(w.pose("bar"), [0.66, -0.2, 0.42])
    np.testing.assert_allclose(w.orientation("bar"), 0.0, atol=1e-12)


def test_the_camera_draws_the_turned_bar_at_the_angle_the_tracker_reads(demos_world: SimWorld) -> None:
    w = demos_world
    w.reset()
    cam = DepthCamera(w.scene.camera, w.camera_mount())
    tracker = Tracker(load_config(ROOT / "modules" / "camera_tracker" / "configs" / "rotate.yaml"))
    for angle in (-60.0, -35.0, 0.0, 20.0, 55.0, 80.0):
        w.set_pose("bar", [0.66, -0.2, 0.42], turned_about_view(np.array([angle]))[0])
        rgb, depth = cam.render(w.primitives())
        (bar,) = tracker.process(rgb, depth)
        f = bar.as_dict()
        assert bar.valid and abs(f["angle"] - angle) < 3.0, f"turned {angle}°, seen {f['angle']:.1f}°"
        assert np.linalg.norm([f["X"] - 660, f["Y"] + 200, f["Z"] - 420]) < 10.0   # mm, root frame


@pytest.mark.timeout(60)
def test_set_pose_and_get_pose_over_rpc_with_and_without_orientation(bus: Bus) -> None:
    bus.spawn("-m", "modules.dart_sim", "--name", "sim_o", "--scene", str(DEMOS), "--no-camera", name="sim_o",
              ready_timeout=30)
    sim = bus.node().client("teoSim/sim/rpc", timeout=5)
    assert sim.call("set", "pose", "bar", 0.6, -0.1, 0.4, 0, 25, -40) == "ok"
    np.testing.assert_allclose(sim.call("get", "pose", "bar"), [0.6, -0.1, 0.4, 0, 25, -40], atol=1e-9)
    assert sim.call("set", "pose", "bar", 0.5, -0.1, 0.4) == "ok"          # the 3-value form keeps the turn
    np.testing.assert_allclose(sim.call("get", "pose", "bar"), [0.5, -0.1, 0.4, 0, 25, -40], atol=1e-9)
    for words, says in ((("set", "pose", "bar", 0.5, 0, 0.4, 10), "needs x y z"),
                        (("set", "pose", "bar", 0.5, 0, 0.4, 10, "up", 0), "needs x y z"),
                        (("set", "pose", "bar", 0.5, 0, 0.4, 0, float("nan"), 0), "roll pitch yaw"),
                        (("set", "pose", "ghost", 0.5, 0, 0.4, 0, 0, 0), "unknown object"),
                        (("get", "pose", "ghost"), "unknown object")):
        with pytest.raises(RpcError, match=says):
            sim.call(*words)
    np.testing.assert_allclose(sim.call("get", "pose", "bar"), [0.5, -0.1, 0.4, 0, 25, -40], atol=1e-9)
