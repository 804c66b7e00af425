"""The tracker on frames rendered by the simulator's camera with known object poses (real OpenCV)."""
from __future__ import annotations

import numpy as np
import pytest

from modules.camera_tracker.tracker import FrameError, Tracker
from shared.sim.camera import Primitive

from .rendered import (BLUE_HSV, GREEN, GREEN_HSV, GREY_HSV, RED, YELLOW, YELLOW_HSV, camera, config, pose,
                       wall)

CENTRES = [(1.0, 0.0, 0.8), (1.0, 0.2, 0.65), (1.0, -0.25, 1.0), (0.8, 0.1, 0.7)]


@pytest.mark.parametrize("shape,size,offset", [("sphere", [0.04], 0.7 * 40), ("box", [0.06] * 3, 30.0)])
def test_3d_centroid_in_the_root_frame_within_10_mm_at_1_m(shape: str, size: list[float], offset: float) -> None:
    cam = camera()
    tracker = Tracker(config([{"name": "m", "colour": YELLOW_HSV, "depth_offset": offset}], cam=cam))
    for centre in CENTRES:
        rgb, depth = cam.render([Primitive(shape, np.array(size), pose(*centre), YELLOW)])
        (obs,) = tracker.process(rgb, depth)
        f = obs.as_dict()
        assert obs.valid
        err = np.linalg.norm([f["X"], f["Y"], f["Z"]] - np.array(centre) * 1000)
        assert err < 10.0, f"{shape} at {centre}: {err:.1f} mm"
        u, v, _ = cam.project(np.array(centre))
        assert abs(f["u"] - u) < 1.5 and abs(f["v"] - v) < 1.5
        assert f["bx"] <= f["u"] <= f["bx"] + f["bw"] and f["area"] > 100
        assert 20 <= f["hue"] <= 35 and f["saturation"] > 200 and f["value"] > 200


@pytest.mark.parametrize("roll", [0.0, 20.0, 45.0, 70.0, -30.0, 88.0])
def test_orientation_within_3_degrees(roll: float) -> None:
    cam = camera()
    tracker = Tracker(config([{"name": "bar", "colour": GREEN_HSV}], cam=cam))
    # a 20 cm bar along root y, rolled about the optical axis: on screen it turns the other way
    rgb, depth = cam.render([Primitive("box", np.array([0.03, 0.2, 0.04]), pose(1.0, 0.05, 0.8, roll), GREEN)])
    angle = tracker.process(rgb, depth)[0].as_dict()["angle"]
    expected = -roll
    diff = (angle - expected + 90) % 180 - 90        # a bar's direction is modulo 180°
    assert abs(diff) < 3.0, f"roll {roll}: angle {angle}"


@pytest.mark.parametrize("painted", [set(), {1, 2, 3}, {0, 5, 10, 15, 7}, set(range(16))])
def test_painted_percent_within_2_points(painted: set[int]) -> None:
    cam = camera()
    tracker = Tracker(config([], surfaces=[{"name": "wall", "bare": GREY_HSV, "paint": BLUE_HSV}], cam=cam))
    rgb, depth = cam.render(wall(painted))
    (obs,) = tracker.process(rgb, depth)
    assert obs.valid and obs.names == ("painted",) and obs.units == ("%",)
    assert abs(obs.values[0] - 100 * len(painted) / 16) < 2.0


def test_painted_percent_counts_only_inside_the_region() -> None:
    cam = camera()
    # columns 0 and 1 lie towards root −y, the right half of the image; the region is the left half
    region = [[0, 0], [319, 0], [319, 479], [0, 479]]
    tracker = Tracker(config([], surfaces=[{"name": "wall", "bare": GREY_HSV, "paint": BLUE_HSV,
                                            "region": region}], cam=cam))
    rgb, depth = cam.render(wall({0, 1, 4, 5}))
    assert tracker.process(rgb, depth)[0].values[0] == 0.0
    rgb, depth = cam.render(wall({2, 3}))
    assert abs(tracker.process(rgb, depth)[0].values[0] - 25.0) < 2.0    # 2 of the 8 squares on the left


def test_block_task_derived_features_and_channel_difference() -> None:
    cam = camera()
    red_at, green_at = np.array([1.0, 0.15, 0.7]), np.array([1.1, -0.1, 0.75])
    feats = [{"name": n, "op": "value", "a": f"red.{c}"} for n, c in (("x1", "X"), ("y1", "Y"), ("z1", "Z"))]
    feats += [{"name": "dx", "op": "diff", "a": "red.X", "b": "green.X"},
              {"name": "ady", "op": "absdiff", "a": "red.Y", "b": "green.Y"},
              {"name": "dist", "op": "distance", "a": "red", "b": "green"}]
    tracker = Tracker(config(
        [{"name": "red", "colour": {"algorithm": "redMinusGreen", "threshold": 55}, "depth_offset": 30},
         {"name": "green", "colour": {"algorithm": "greenMinusRed", "threshold": 55}, "depth_offset": 30}],
        derived=[{"name": "blocks", "features": feats}], cam=cam))
    cube = np.array([0.06] * 3)
    rgb, depth = cam.render([Primitive("box", cube, pose(*red_at), RED), Primitive("box", cube, pose(*green_at), GREEN)])
    blocks = {o.name: o for o in tracker.process(rgb, depth)}["blocks"]
    f = blocks.as_dict()
    assert blocks.valid and blocks.names == ("x1", "y1", "z1", "dx", "ady", "dist")
    assert np.allclose([f["x1"], f["y1"], f["z1"]], red_at * 1000, atol=10)
    assert abs(f["dx"] - (red_at[0] - green_at[0]) * 1000) < 15
    assert abs(f["ady"] - 250) < 15 and abs(f["dist"] - np.linalg.norm(red_at - green_at) * 1000) < 15


def test_an_object_not_seen_is_invalid_with_nan_never_zeros_and_so_is_what_derives_from_it() -> None:
    cam = camera()
    tracker = Tracker(config([{"name": "red", "colour": {"algorithm": "redMinusGreen"}},
                              {"name": "green", "colour": GREEN_HSV}],
                             derived=[{"name": "pair", "features": [{"name": "d", "op": "distance",
                                                                     "a": "red", "b": "green"}]}], cam=cam))
    rgb, depth = cam.render([Primitive("box", np.array([0.06] * 3), pose(1.0, 0.0, 0.8), GREEN)])
    obs = {o.name: o for o in tracker.process(rgb, depth)}
    assert obs["green"].valid
    assert not obs["red"].valid and np.isnan(obs["red"].values).all()
    assert not obs["pair"].valid and np.isnan(obs["pair"].values).all()


def test_n_largest_blobs_and_specks_removed_by_opening() -> None:
    cam = camera()
    tracker = Tracker(config([{"name": "ball", "colour": YELLOW_HSV, "blobs": 2, "open": 5,
                               "features": ["u", "v", "area"]}], cam=cam))
    prims = [Primitive("sphere", np.array([0.05]), pose(1.0, 0.2, 0.8), YELLOW),
             Primitive("sphere", np.array([0.03]), pose(1.0, -0.2, 0.8), YELLOW),
             Primitive("sphere", np.array([0.002]), pose(1.0, 0.0, 0.6), YELLOW)]      # a 2 px speck
    rgb, depth = cam.render(prims)
    big, small = tracker.process(rgb, depth)
    assert (big.name, small.name) == ("ball-0", "ball-1") and big.names == ("u", "v", "area")
    assert big.values[2] > small.values[2] > 100
    assert big.values[0] < 320 < small.values[0]          # root +y is image left
    rgb, depth = cam.render(prims[2:])
    assert not any(o.valid for o in tracker.process(rgb, depth))


def test_frames_of_the_wrong_size_or_type_are_refused_by_name() -> None:
    tracker = Tracker(config([{"name": "m", "colour": YELLOW_HSV}]))
    rgb, depth = camera().render([])
    with pytest.raises(FrameError, match="depth image is \\(240, 320\\)"):
        tracker.process(rgb, depth[::2, ::2])
    with pytest.raises(FrameError, match="colour image is \\(480, 640\\) uint16"):
        tracker.process(depth, depth)
    with pytest.raises(FrameError, match="no depth image"):
        tracker.process(rgb, None)


def test_annotated_image_marks_each_blob() -> None:
    cam = camera()
    tracker = Tracker(config([{"name": "m", "colour": YELLOW_HSV}], cam=cam))
    rgb, depth = cam.render([Primitive("sphere", np.array([0.05]), pose(1.0, 0.0, 0.8), YELLOW)])
    img = tracker.annotate(rgb, tracker.process(rgb, depth))
    assert img.shape == rgb.shape and not np.array_equal(img, rgb)
    assert (img == (255, 0, 255)).all(axis=-1).sum() > 50            # the outline
