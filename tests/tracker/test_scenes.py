"""The scene files' objects are where the head camera sees them: frames rendered by the simulator
from each scene at TEO's zero pose, tracked with the configs that go with them (real DART, OpenCV)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from modules.camera_tracker.config import TrackerConfig, load_config
from modules.camera_tracker.tracker import Tracker
from shared.sim.camera import DepthCamera
from shared.scene import load_scene
from shared.sim.world import SimWorld
from shared.robot import load_robot

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "modules" / "camera_tracker" / "configs"


@pytest.fixture(scope="module")
def teo():
    return load_robot("teo")


def seen(teo, scene: str | Path, config: Path, objects: list[str]) -> tuple[dict[str, dict[str, float]], SimWorld]:
    """Features of `objects` in one rendered frame of `scene`, with the config's extrinsics set to
    the scene's camera (the configs carry the demos scene's 25° head camera)."""
    world = SimWorld(teo, load_scene(scene))
    cam = DepthCamera(world.scene.camera, world.camera_mount())
    cfg = load_config(config).model_dump()
    cfg["extrinsics"] = cam.pose.tolist()
    rgb, depth = cam.render(world.primitives())
    out = {o.name: o for o in Tracker(TrackerConfig.model_validate(cfg)).process(rgb, depth)}
    assert all(out[n].valid for n in objects), {n: out[n].valid for n in objects}
    return {n: out[n].as_dict() for n in objects}, world


def test_the_blocks_scene_camera_sees_both_blocks_where_they_are(teo) -> None:
    f, world = seen(teo, "blocks", CONFIGS / "blocks.yaml", ["red", "green"])
    for name, feats in f.items():
        err = np.linalg.norm([feats["X"], feats["Y"], feats["Z"]] - world.pose(name) * 1000)
        assert err < 15.0, f"{name}: {err:.1f} mm"


def test_the_demos_scene_camera_sees_marker_bar_and_blocks(teo) -> None:
    scene = ROOT / "modules" / "demonstrator" / "scenes" / "demos.yaml"
    assert load_scene(scene).camera.pitch_deg == 25                       # what the configs' extrinsics assume
    seen(teo, scene, CONFIGS / "marker.yaml", ["marker"])
    seen(teo, scene, ROOT / "modules" / "camera_tracker" / "configs" / "rotate.yaml", ["bar"])
    f, world = seen(teo, scene, CONFIGS / "blocks.yaml", ["red", "green"])
    for name in ("red", "green"):                                           # not the blue bar
        assert np.linalg.norm([f[name][c] for c in "XYZ"] - world.pose(name) * 1000) < 15.0
