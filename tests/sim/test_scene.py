"""Scene files and the paint rule (pure parts, no DART)."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from shared.scene import PaintWall, SceneError, WallSpec, load_scene
from shared.robot import fk, ik, load_robot


@pytest.mark.parametrize("name", ["paint_wall", "clean", "blocks"])
def test_shipped_scenes_load(name: str) -> None:
    scene = load_scene(name)
    assert scene.robot == "teo"
    assert scene.camera.width == 640 and scene.camera.fx == 525.0


def test_bad_scene_names_file_line_and_field(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: teo\nobjects:\n  - name: a\n    shape: box\n    size: [0.1, 0.1]\n"
                   "    colour: [1, 2, 3]\n")
    with pytest.raises(SceneError, match=r"bad\.yaml:5: objects\.a\.size: .*3 positive"):
        load_scene(bad)
    bad.write_text("robot: teo\nwall:\n  rows: 4\n  colour: [300, 0, 0]\n")
    with pytest.raises(SceneError, match=r"bad\.yaml:4: wall\.colour\[0\]"):
        load_scene(bad)
    bad.write_text("robot: [teo\n")
    with pytest.raises(SceneError, match="not valid YAML"):
        load_scene(bad)
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(tmp_path / "missing.yaml")


def test_wall_geometry_is_the_lab_grid() -> None:
    wall = PaintWall(WallSpec())
    assert wall.centres.shape == (16, 3)
    np.testing.assert_allclose(wall.centres[0], [0.6, -0.8, 0.32])
    np.testing.assert_allclose(wall.centres[15], [0.6, -0.2, 0.92])
    np.testing.assert_allclose(np.unique(wall.centres[:, 2]), [0.32, 0.52, 0.72, 0.92])


def test_sweep_paints_each_square_once_in_order_and_reset_clears() -> None:
    wall = PaintWall(WallSpec())
    # a horizontal sweep 5 cm in front of the bottom row, from +y to −y
    ys = np.linspace(0.0, -1.0, 201)
    path = np.stack([np.full_like(ys, 0.55), ys, np.full_like(ys, 0.32)], axis=1)[:, None, :]
    pct = wall.paint_path(path)
    assert wall.order == [3, 2, 1, 0]
    assert pct[-1] == 25.0 and np.all(np.diff(pct) >= 0)
    # the percentage rises exactly where the sweep first comes within 0.12 m of square 3
    first = np.argmax(np.linalg.norm(path[:, 0] - wall.centres[3], axis=1) <= 0.12)
    assert pct[first - 1] == 0.0 and pct[first] == 6.25
    again = wall.paint_path(path[::-1])           # sweeping back paints nothing new
    assert wall.order == [3, 2, 1, 0] and np.all(again == 25.0)
    wall.reset()
    assert wall.order == [] and wall.percent == 0.0 and not wall.painted.any()


def test_painting_point_by_point_equals_the_whole_path() -> None:
    rng = np.random.default_rng(1)
    path = rng.uniform([0.4, -1.0, 0.2], [0.7, 0.0, 1.0], size=(60, 2, 3))
    whole, stepwise = PaintWall(WallSpec()), PaintWall(WallSpec())
    pct = whole.paint_path(path)
    step_pct = [stepwise.paint_path(p[None])[0] for p in path]
    assert whole.order == stepwise.order and len(whole.order) > 3
    np.testing.assert_array_equal(pct, step_pct)


def test_far_points_paint_nothing() -> None:
    wall = PaintWall(WallSpec())
    assert wall.paint_path(np.array([[[0.0, 0.0, 0.0]]]))[0] == 0.0 and wall.order == []


def test_painting_a_batch_equals_painting_each_copy_on_its_own() -> None:
    rng = np.random.default_rng(2)
    paths = rng.uniform([0.4, -1.0, 0.2], [0.7, 0.0, 1.0], size=(7, 40, 1, 3))
    still = np.array([[0.55, -0.6, 0.52]])                 # a resting hand over square 5
    wall = PaintWall(WallSpec())
    wall.paint_path(np.array([[wall.centres[10]]]))        # square 10 painted before the batch
    percent, orders = wall.paint_batch(paths, still)
    assert wall.order == [10] and percent.shape == (7, 40)
    for b in range(7):
        alone = PaintWall(WallSpec())
        alone.order = [10]
        pct = alone.paint_path(np.concatenate([paths[b], np.broadcast_to(still, (40, 1, 3))], axis=1))
        assert orders[b] == alone.order and orders[b][:2] == [10, 5]
        np.testing.assert_array_equal(percent[b], pct)
    assert len({tuple(o) for o in orders}) > 1               # the copies really differ


def _painting_point(scene) -> tuple[str, object]:
    """The painting arm of a scene and that arm with its tool point moved to the object it holds."""
    held = next(o for o in scene.objects if o.attached_to)
    arm = load_robot(scene.robot).part(held.attached_to)
    grip = np.eye(4)
    grip[:3, 3] = held.grip
    return held.attached_to, dataclasses.replace(arm, tool=arm.tool @ grip)


@pytest.mark.parametrize("joints, tolerance", [(range(6), 0.01), ((0, 1, 3), 0.05)])
def test_every_square_of_the_paint_wall_is_reachable_by_the_painting_arm(joints, tolerance) -> None:
    scene = load_scene("paint_wall")
    name, brush = _painting_point(scene)
    assert name == "rightArm"
    # joints outside `joints` held at zero, as a planner evolving only those joints has them
    brush = dataclasses.replace(brush, joints=tuple(
        j if i in joints else dataclasses.replace(j, lower=0.0, upper=0.0) for i, j in enumerate(brush.joints)))
    wall = PaintWall(scene.wall)
    for square, centre in enumerate(wall.centres):
        target = np.eye(4)
        target[:3, 3] = centre
        q = ik(brush, target, orientation_weight=0.0).q_deg
        assert ((q >= brush.lower) & (q <= brush.upper)).all()
        point = fk(brush, q)[:3, 3]
        assert np.linalg.norm(point - centre) <= tolerance, f"square {square}: {np.linalg.norm(point - centre):.3f} m"
        wall.reset()
        wall.paint_path(point[None, None])
        assert wall.order == [square]                   # that square alone: the wall can be painted in order
