"""One definition of the scripted actions: the demonstrator's poses (50 Hz, m) and the feature files
written from them (25 Hz, mm, % painted) are the same motion, and the camera the synthetic sets
assume is the demos scene's."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from modules.cgda_planner import demonstrations as planner_demos
from shared import scripted
from shared.cgda.data import Demonstration, DemonstrationSet
from shared.cgda.dmf import DemonstrationSelector, FeatureSelector, select
from shared.cgda.synthetic import BLOCK_FEATURES, OBJECTS, RATE_HZ, THESIS_TABLE, block_features
from shared.scene import PaintWall, load_scene
from shared.robot import load_robot
from shared.sim.camera import DepthCamera
from shared.sim.world import SimWorld

ROOT = Path(__file__).resolve().parents[2]
DEMOS_SCENE = ROOT / "modules" / "demonstrator" / "scenes" / "demos.yaml"


def _demonstrator(action: str, count: int, seed: int, bad: int, duration: float,
                  **where: object) -> list[scripted.Demonstration]:
    """What the demonstrator sends with `--action --count --seed --bad --duration`."""
    return scripted.demonstrations(action, count, np.random.default_rng(seed), bad=bad, duration=duration, **where)


@pytest.mark.parametrize("seed", [0, 5])
def test_the_clean_feature_file_is_the_demonstrators_path_every_other_pose_in_mm(tmp_path: Path, seed: int) -> None:
    files = planner_demos.clean(tmp_path, scripted.HAND * 1000, seed=seed, noise_mm=0.0)
    shown = _demonstrator("clean", 7, seed, bad=1, duration=10.0)
    assert len(files) == len(shown) and [d.bad for d in shown] == [False] * 6 + [True]
    for f, d in zip(files, shown):
        rows = np.loadtxt(f, delimiter=",", skiprows=1)
        poses = d.paths["marker"][::2]                               # 50 Hz → 25 Hz
        assert rows.shape == (len(poses), 4)
        np.testing.assert_allclose(rows[:, 0], d.t[::2], atol=1e-4)
        np.testing.assert_allclose(rows[:, 1:], 1000 * poses, atol=1e-4)


def test_the_paint_feature_file_paints_what_the_demonstrators_path_paints(tmp_path: Path) -> None:
    """The same squares in the same order, each at the same instant within one 25 Hz sample."""
    wall, order = load_scene("paint_wall").wall, [0, 1, 2, 3, 7, 6, 5, 4]
    files = planner_demos.paint(tmp_path, wall, order, seed=2, noise=0.0)
    shown = _demonstrator("paint", 6, 2, bad=1, duration=len(order), wall=wall, order=order)
    squares = len(PaintWall(wall).centres)
    for k, (f, d) in enumerate(zip(files, shown)):
        rows = np.loadtxt(f, delimiter=",", skiprows=1)
        paint = PaintWall(wall)
        percent = paint.paint_path(d.paths["marker"])
        assert paint.order == (order if k < 5 else order[::-1][:4])
        at_50 = np.searchsorted(np.rint(percent / 100 * squares), np.arange(1, len(paint.order) + 1)) / scripted.RATE
        at_25 = np.searchsorted(np.rint(rows[:, 1] / 100 * squares), np.arange(1, len(paint.order) + 1)) / 25.0
        assert np.all((at_25 >= at_50) & (at_25 - at_50 < 1 / 25 + 1e-9))
        np.testing.assert_allclose(rows[-1, 2:], 1000 * paint.centres[paint.order, 1:].mean(axis=0), atol=1e-3)


def test_resampling_keeps_the_poses_at_the_shared_instants() -> None:
    d = scripted.demonstration("rotate", np.random.default_rng(1), duration=2.0)
    half = d.resampled(scripted.RATE / 2)
    np.testing.assert_allclose(half.t, d.t[::2])
    np.testing.assert_allclose(half.paths["bar"], d.paths["bar"][::2], atol=1e-12)
    np.testing.assert_allclose(scripted.seen_angle(half.rpy["bar"]), scripted.seen_angle(d.rpy["bar"][::2]), atol=1e-9)
    fine = d.resampled(200.0)
    assert fine.t[-1] == pytest.approx(d.t[-1], abs=1 / 200) and np.abs(np.diff(fine.paths["bar"], axis=0)).max() < 1e-3


def test_the_seen_angle_undoes_the_turn_about_the_view() -> None:
    angles = np.linspace(-170.0, 170.0, 35)
    np.testing.assert_allclose(scripted.seen_angle(scripted.turned_about_view(angles)), angles, atol=1e-9)


@pytest.mark.parametrize("table", [scripted.TABLE, THESIS_TABLE])
def test_one_block_task_at_either_table(table: scripted.Table) -> None:
    rng = np.random.default_rng(7)
    good, bad = scripted.blocks(rng, table=table), scripted.blocks(rng, bad=True, table=table)
    gap = np.linalg.norm(good.paths["green"] - good.paths["red"], axis=1)
    assert table.reach[0] - 0.01 < gap[0] < table.reach[1] + 0.01 and abs(gap[-1] - table.touch) < 0.005
    assert np.ptp(good.paths["red"], axis=0).max() == 0                     # left alone
    assert table.reach[0] - 0.01 < np.linalg.norm(bad.paths["red"][-1] - bad.paths["red"][0]) < table.reach[1] + 0.01


def test_the_synthetic_sets_see_with_the_demos_scenes_camera_and_objects() -> None:
    scene = load_scene(DEMOS_SCENE)
    pose = DepthCamera(scene.camera, SimWorld(load_robot("teo"), scene).camera_mount()).pose
    np.testing.assert_allclose(pose[:3, 3], scripted.CAMERA, atol=1e-3)
    np.testing.assert_allclose(pose[:3, 2], scripted.view_axis(), atol=1e-9)
    objects = {o.name: o for o in scene.objects}
    faces = {"sphere": lambda s: np.pi * s[0] ** 2, "box": lambda s: s[1] * s[2]}   # the face towards the camera
    for name, (colour, face) in OBJECTS.items():
        assert tuple(objects[name].colour) == colour
        assert faces[objects[name].shape](objects[name].size) == pytest.approx(face)


def test_the_demonstrator_brings_the_green_block_from_the_four_diagonals_in_turn() -> None:
    shown = _demonstrator("blocks", 8, 3, bad=0, duration=1.0)
    start = np.array([d.paths["green"][0] - d.paths["red"][0] for d in shown])[:, :2]
    sides = np.degrees(np.arctan2(start[:, 1], start[:, 0])) % 360
    assert np.all(np.abs(sides % 90 - 45) < 15.01)                          # near a diagonal
    np.testing.assert_array_equal(sides // 90, [0, 1, 2, 3, 0, 1, 2, 3])    # each quadrant in turn


@pytest.mark.parametrize("duration", [5.0, 1.0])
def test_the_demonstrators_block_task_gives_the_thesis_selection(duration: float) -> None:
    """Thesis 7.1 from the motion alone, measured as the synthetic set measures (25 Hz, 3 mm noise)
    with DMF's defaults: the 2 wrong demonstrations go, and of the features those that depend on
    the side the green block comes from (x2, y2, x1-x2, y1-y2), not |x1-x2|, |y1-y2| or dist."""
    rng = np.random.default_rng(11)
    demos = []
    for k, d in enumerate(_demonstrator("blocks", 10, 4, bad=2, duration=duration)):
        d = d.resampled(RATE_HZ)
        red, green = (1000 * d.paths[b] + rng.normal(0, 3.0, (len(d.t), 3)) for b in ("red", "green"))
        demos.append(Demonstration(d.t, block_features(red, green), BLOCK_FEATURES, f"blocks/{k + 1}"))
    result = select(DemonstrationSet(demos), DemonstrationSelector(), FeatureSelector())
    assert result.demonstrations.discarded_.tolist() == [8, 9]
    assert set(result.features.discarded_) == {"x2", "y2", "x1-x2", "y1-y2"}
    assert result.features.scores_.max() > 1.0 > 0.0 > np.sort(result.features.scores_)[-5]   # not a near thing
