"""Demonstrations recorded in simulation: the scripted paths (and that TEO can reach them), then
apps/record_demos.yaml end to end (real DART simulator, camera, tracker, recorder, demonstrator)
for CLEAN and ROTATE, and `cgda learn` on what it left."""
from __future__ import annotations

import dataclasses
import itertools
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from shared.sim.camera import DepthCamera
from shared.scene import PaintWall, load_scene
from shared.sim.world import SimWorld
from shared.scripted import ACTIONS, HAND, PATCH, RATE, SPREAD, VIEW_PITCH, demonstration, view_axis
from shared.robot import Part, ik, load_robot
from tests.recorder.apprun import CGDA, ROOT, run_app

DEMOS_SCENE = ROOT / "modules" / "demonstrator" / "scenes" / "demos.yaml"


def test_clean_is_one_turn_of_a_30_cm_circle_and_repetitions_differ_like_a_person_s() -> None:
    rng = np.random.default_rng(3)
    demos = [demonstration("clean", rng, duration=4.0) for _ in range(4)]
    for d in demos:
        p = d.paths["marker"]
        centre = (p.max(axis=0) + p.min(axis=0)) / 2
        diameter = 2 * np.linalg.norm(p[:, 1:] - centre[1:], axis=1).mean()
        assert abs(diameter - 0.30) < 0.02 and np.ptp(p[:, 0]) < 0.01       # a circle in the y–z plane
        assert np.linalg.norm(p[0] - p[-1]) < 0.03                          # one whole revolution
        speed = np.linalg.norm(np.diff(p, axis=0), axis=1) * RATE
        assert speed.max() < 2.0                                            # a hand, not a jump
    durations = [d.t[-1] for d in demos]
    assert np.ptp(durations) > 0.1 and all(3.0 < t < 5.1 for t in durations)
    bad = demonstration("clean", rng, bad=True, duration=4.0).paths["marker"]
    assert np.ptp(bad[:, 1]) < 0.2                                          # a wrong, smaller movement


@pytest.mark.parametrize("action", ACTIONS)
def test_every_action_gives_smooth_paths_for_scene_objects(action: str) -> None:
    d = demonstration(action, np.random.default_rng(0), duration=2.0)
    objects = {o.name for o in load_scene(DEMOS_SCENE).objects}
    assert set(d.paths) <= objects and set(d.rpy) <= set(d.paths) and len(d.t) > 50
    for p in [*d.paths.values(), *d.rpy.values()]:
        assert p.shape == (len(d.t), 3) and np.isfinite(p).all()
    for p in d.paths.values():
        assert np.abs(np.diff(p, axis=0)).max() < 0.05
    for r in d.rpy.values():
        assert np.abs(np.diff(r, axis=0)).max() < 5.0                       # degrees per 20 ms
    if action == "blocks":
        assert np.ptp(d.paths["red"], axis=0).max() == 0                    # the red block is left alone
        gap = np.linalg.norm(d.paths["red"] - d.paths["green"], axis=1)
        assert gap[-1] < gap[0] - 0.1                                       # green is brought to it


def _screen_angle(rpy_deg: np.ndarray) -> np.ndarray:
    """Angle (deg) of the object's y axis about the camera axis, counter-clockwise as seen."""
    from scipy.spatial.transform import Rotation
    y = Rotation.from_euler("xyz", rpy_deg, degrees=True).apply([0.0, 1.0, 0.0])
    d = view_axis()
    assert np.abs(y @ d).max() < 1e-9                                       # stays across the view
    return np.degrees(np.arctan2(np.cross([0.0, 1.0, 0.0], y) @ -d, y[:, 1]))


def test_rotate_turns_the_bar_about_the_camera_axis_in_place() -> None:
    rng = np.random.default_rng(5)
    turns = []
    for _ in range(4):
        d = demonstration("rotate", rng, duration=3.0)
        a = _screen_angle(d.rpy["bar"])
        turns.append(a[-1] - a[0])
        assert -41 < a[0] < -29 and np.ptp(d.paths["bar"], axis=0).max() < 0.01   # turned, not carried
    assert all(65 < t < 100 for t in turns) and np.ptp(turns) > 3            # each turn a little different
    bad = _screen_angle(demonstration("rotate", rng, bad=True, duration=3.0).rpy["bar"])
    assert -30 < bad[-1] - bad[0] < -5                                      # a small turn the wrong way
    cam = DepthCamera(load_scene(DEMOS_SCENE).camera, SimWorld(load_robot("teo"), load_scene(DEMOS_SCENE))
                      .camera_mount())
    np.testing.assert_allclose(cam.pose[:3, 2], view_axis(VIEW_PITCH), atol=1e-9)  # the axis is the camera's


def _held_marker() -> tuple[Part, Part]:
    """TEO's left arm and its chain to the marker held as in the CLEAN scene (its grip from the tool point)."""
    arm = load_robot("teo").parts["leftArm"]
    (marker,) = [o for o in load_scene("clean").objects if o.name == "marker"]
    assert marker.attached_to == "leftArm"
    grip = np.eye(4)
    grip[:3, 3] = marker.grip
    return arm, dataclasses.replace(arm, tool=arm.tool @ grip)


def _assert_reached(paths: list[np.ndarray]) -> None:
    arm, held = _held_marker()
    for path in paths:
        q = None
        for point in path:
            target = np.eye(4)
            target[:3, 3] = point
            r = ik(held, target, q, orientation_weight=0.0, tol_position=1e-4)
            assert r.converged, f"{point} unreachable: {r.position_error * 1000:.1f} mm short"
            assert (r.q_deg >= arm.lower).all() and (r.q_deg <= arm.upper).all()
            q = r.q_deg


def test_teo_s_left_arm_reaches_every_point_of_every_demonstrated_clean_circle() -> None:
    """Wherever within SPREAD a repetition is done, so TEO can redo what it is shown."""
    rng = np.random.default_rng(0)
    paths = [demonstration("clean", rng, duration=2.0).paths["marker"][::2] for _ in range(4)]
    turn = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    for corner in itertools.product((-1, 1), repeat=3):                     # the extremes of SPREAD
        paths.append(HAND + np.array(corner) * SPREAD + 0.16 * np.stack(
            [np.zeros_like(turn), np.cos(turn), np.sin(turn)], axis=1))
    _assert_reached(paths)


def test_teo_s_left_arm_reaches_every_square_of_the_paint_patch_and_the_presses_between() -> None:
    rng = np.random.default_rng(0)
    good, bad = (demonstration("paint", rng, bad=b, duration=4.0).paths["marker"] for b in (False, True))
    gap = np.linalg.norm(good[:, None] - PaintWall(PATCH).centres[None], axis=2).min(axis=0)
    assert (gap < 1e-3).all()                                               # every square is pressed
    _assert_reached([good[::3], bad[::3]])


def _record(tmp_path: Path, action: str, overrides: dict[str, dict]) -> list[Path]:
    """Runs apps/record_demos.yaml with `overrides` merged into its modules' parameters."""
    demos = run_app(tmp_path, "record_demos.yaml", overrides, timeout=80)
    key = overrides.get("recorder", {}).get("key", "tracker/marker/features")
    files = sorted((demos / action).glob(f"*/{key}/data.log"))
    assert [f.parts[-5] for f in files] == ["001", "002", "003"]
    return files


def _learn(tmp_path: Path, files: list[Path], name: str) -> dict:
    learn = subprocess.run([*CGDA, "learn", *map(str, files), "--name", name, "--library", str(tmp_path / "lib"),
                            "--json"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert learn.returncode == 0, learn.stderr
    assert (tmp_path / "lib" / f"{name}.json").is_file()
    return json.loads(learn.stdout)


@pytest.mark.timeout(90)
def test_record_demos_app_end_to_end_then_cgda_learn(tmp_path: Path) -> None:
    files = _record(tmp_path, "clean", {"demonstrator": dict(count=3, duration=2.0, bad=1)})
    for f in files:
        rows = np.loadtxt(f)
        assert rows.shape[1] == 5 and len(rows) > 12                      # id, stamp, X Y Z at ≥ 8 Hz, busy or not
        centre = (rows[:, 2:].max(axis=0) + rows[:, 2:].min(axis=0)) / 2
        assert np.abs(centre - HAND * 1000).max() < 40, centre             # where TEO's left arm reaches, mm
    good = np.loadtxt(files[0])[:, 2:]
    assert np.ptp(good[:, 1]) > 250 and np.ptp(good[:, 2]) > 250          # the 30 cm circle, seen in mm
    model = _learn(tmp_path, files, "clean")
    names = [f["name"] for f in model["features"]]
    assert names and set(names) <= {"X", "Y", "Z"}                     # named by the info.log, not col0…
    assert all(f["unit"] == "mm" for f in model["features"])
    assert [d["name"] for d in model["provenance"]["discarded_demonstrations"]] == [str(files[2])]


@pytest.mark.timeout(90)
def test_recorded_rotate_demonstrations_give_an_angle_trajectory_cgda_learn_generalizes(tmp_path: Path) -> None:
    files = _record(tmp_path, "rotate", {
        "tracker": {"tracker": "modules/camera_tracker/configs/rotate.yaml"},
        "recorder": {"key": "tracker/bar/features"},
        "demonstrator": dict(action="rotate", count=3, duration=2.0, bad=1)})
    angles = [np.loadtxt(f)[:, 5] for f in files]                       # id, stamp, x y z, angle
    for a in angles[:2]:
        assert len(a) > 12 and -42 < a[0] < -28 and a[-1] - a[0] > 60      # the turn, seen through the camera
        assert np.abs(np.diff(a)).max() < 15                               # followed frame by frame, no wrap
    assert -32 < angles[2][-1] - angles[2][0] < -3                         # the wrong, small turn back
    model = _learn(tmp_path, files, "rotate")
    names = [f["name"] for f in model["features"]]
    assert "angle" in names
    assert [d["name"] for d in model["provenance"]["discarded_demonstrations"]] == [str(files[2])]
    learned = np.array(model["points"])[:, names.index("angle")]
    assert learned[0] < -10 and learned[-1] - learned[0] > 30 and np.all(np.diff(learned) > 0)   # a generalized turn
