"""The thesis's recordings through the simulated camera (ch. 7.1, 7.2), rendered by DART and tracked
by OpenCV: the recognition tracker sees only the object an action uses (the demonstrator puts the
other away), and the block task's frames give DMF the thesis's selection."""
from __future__ import annotations

import numpy as np
import pytest

from modules.camera_tracker.config import load_config
from modules.camera_tracker.tracker import Tracker
from shared import scripted
from shared.cgda.data import Demonstration, DemonstrationSet, Feature
from shared.cgda.dmf import DemonstrationSelector, FeatureSelector, select
from shared.cgda.generalization import Generalizer
from shared.cgda.recognition import cost_matrix
from shared.cgda.synthetic import FOCAL_PX, OBJECTS
from shared.robot import load_robot
from shared.scene import load_scene
from shared.sim.camera import DepthCamera
from shared.sim.world import SimWorld
from tests.recorder.apprun import ROOT

DEMOS_SCENE = ROOT / "modules" / "demonstrator" / "scenes" / "demos.yaml"
BLOCKS = ROOT / "modules" / "camera_tracker" / "configs" / "blocks.yaml"
RECOGNITION = ROOT / "modules" / "camera_tracker" / "configs" / "recognition.yaml"
HUE = {"marker": 26.0, "bar": 120.0}       # OpenCV hue of the scene's yellow and blue


def test_the_recognition_tracker_follows_the_object_each_action_uses() -> None:
    world = SimWorld(load_robot("teo"), load_scene(DEMOS_SCENE))
    camera = DepthCamera(world.scene.camera, world.camera_mount())
    np.testing.assert_allclose(load_config(RECOGNITION).extrinsics, camera.pose, atol=1e-6)
    tracker = Tracker(load_config(RECOGNITION))
    for action in ("move", "rotate", "clean", "paint"):
        d = scripted.demonstration(action, np.random.default_rng(0), duration=1.0)
        ((used, path),) = d.paths.items()
        for other in {"marker", "bar"} - {used}:
            world.set_pose(other, scripted.AWAY)
        for k in (0, len(d.t) // 2):
            world.set_pose(used, path[k], d.rpy[used][k] if used in d.rpy else None)
            (held,) = [o for o in tracker.process(*camera.render(world.primitives())) if o.name == "held"]
            f = held.as_dict()
            assert held.valid and list(f) == ["X", "Y", "Z", "area", "hue", "saturation", "value", "angle"]
            assert np.linalg.norm([f["X"], f["Y"], f["Z"]] - 1000 * path[k]) < 20, (action, k, f)
            assert abs(f["hue"] - HUE[used]) < 3, (action, f["hue"])


def test_the_block_task_seen_through_the_camera_gives_the_thesis_selection() -> None:
    """Thesis 7.1 through the simulated camera and the tracker, frame by frame without the bus (the
    apps run end to end in the lead's `cgda thesis --quick`): 10 short demonstrations of the
    demonstrator's block task at 8 frames/s, then DMF with its defaults."""
    world = SimWorld(load_robot("teo"), load_scene(DEMOS_SCENE))
    camera = DepthCamera(world.scene.camera, world.camera_mount())
    tracker = Tracker(load_config(BLOCKS))
    demos = []
    for k, d in enumerate(scripted.demonstrations("blocks", 10, np.random.default_rng(0), bad=2, duration=1.0)):
        d = d.resampled(8.0)
        rows = []
        for i in range(len(d.t)):
            for name in ("red", "green"):
                world.set_pose(name, d.paths[name][i])
            (seen,) = [o for o in tracker.process(*camera.render(world.primitives())) if o.name == "blocks"]
            assert seen.valid or d.bad, (k, i)
            rows.append(seen.values)
        features = tuple(Feature(n, u) for n, u in zip(seen.names, seen.units))
        keep = np.isfinite(rows).all(axis=1)                  # a wrong one may hide a block behind the other
        demos.append(Demonstration(d.t[keep], np.array(rows)[keep], features, f"blocks/{k + 1:03d}"))
    result = select(DemonstrationSet(demos), DemonstrationSelector(), FeatureSelector())
    assert result.demonstrations.discarded_.tolist() == [8, 9]
    assert set(result.features.discarded_) == {"x2", "y2", "x1-x2", "y1-y2"}


def _seen(d: scripted.Demonstration) -> Demonstration:
    """What the recognition tracker measures of the held object, without the camera: X Y Z (mm),
    area (px2, from its depth) and angle on screen (deg; the marker's is 0)."""
    ((name, path),) = d.paths.items()
    depth = (path - scripted.CAMERA) @ scripted.view_axis()
    angle = scripted.seen_angle(d.rpy[name]) if name in d.rpy else np.zeros(len(d.t))
    values = np.column_stack([1000 * path, FOCAL_PX**2 * OBJECTS[name][1] / depth**2, angle])
    names = (("X", "mm"), ("Y", "mm"), ("Z", "mm"), ("area", "px2"), ("angle", "deg"))
    return Demonstration(d.t, values, tuple(Feature(n, u) for n, u in names), d.action)


@pytest.mark.timeout(20)
@pytest.mark.parametrize("count, duration", [(7, 8.0), (5, 3.0)])
def test_each_scripted_action_is_recognized_10_times_cheaper_than_the_best_wrong_one(count: int,
                                                                                   duration: float) -> None:
    """Thesis 7.2 on the paths the demonstrator shows (the app's size and the reduced one): each
    action's last repetition against every action's others, generalized at `RECOGNITION_PERIOD`, DTW,
    on what the camera measures (colour left out: constant per object, it only sets ROTATE apart)
    and on X Y Z alone; each query's own action ≥ 10× below any other."""
    for seed in (0, 1):
        rng = np.random.default_rng(seed)
        seen = {a: [_seen(d.resampled(25.0)) for d in scripted.demonstrations(a, count, rng, duration=duration)]
                for a in ("move", "rotate", "clean", "paint")}
        for names in (None, ("X", "Y", "Z")):
            demos = {a: [d.select(names) if names else d for d in ds] for a, ds in seen.items()}
            models = [Generalizer(period=scripted.RECOGNITION_PERIOD).fit(DemonstrationSet(ds[:-1]), a).model_
                      for a, ds in demos.items()]
            m = cost_matrix([ds[-1] for ds in demos.values()], models, "dtw")
            wrong = np.where(np.eye(len(m), dtype=bool), np.inf, m).min(axis=1)
            ratio = wrong / np.diag(m)
            assert (ratio >= 10).all(), (seed, names, dict(zip(demos, ratio.round(1))))
