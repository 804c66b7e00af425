"""What each feature is called and measured in: hue as a circle (red wraps it), a unit for every
name, the planner's `X Y Z` (real OpenCV on frames rendered by the simulator's camera)."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.stats import circmean, circstd

from modules.camera_tracker.config import BLOB_FEATURES, ColourSpec, ConfigError, load_config
from modules.camera_tracker.tracker import HUE_CIRCLE, Tracker
from shared.sim.camera import Primitive

from .rendered import BLUE, BLUE_HSV, GREEN_HSV, GREY_HSV, YELLOW, YELLOW_HSV, camera, config, pose, wall

CONFIGS = Path(__file__).resolve().parents[2] / "modules" / "camera_tracker" / "configs"
ORANGE_RED, CRIMSON = (230, 30, 0), (230, 0, 30)                 # OpenCV hue 4 and 176: either side of 0
RED_HSV = {"hsv": [{"lo": [0, 120, 120], "hi": [10, 255, 255]}, {"lo": [170, 120, 120], "hi": [180, 255, 255]}]}


def _two_tone(left: tuple[int, int, int], right: tuple[int, int, int], left_width: float) -> list[Primitive]:
    """Two flat panels side by side at 1 m, touching: one blob of two colours."""
    return [Primitive("box", np.array([0.01, left_width, 0.1]), pose(1.0, left_width / 2, 0.8), left),
            Primitive("box", np.array([0.01, 0.1, 0.1]), pose(1.0, -0.05, 0.8), right)]


def _ball(colour: tuple[int, int, int]) -> list[Primitive]:
    return [Primitive("sphere", np.array([0.05]), pose(1.0, 0.0, 0.8), colour)]


def _hue_pixels(rgb: np.ndarray, colour: dict) -> np.ndarray:
    """The OpenCV hue of every pixel of the colour, the reference the tracker is checked against."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    return hsv[..., 0][Tracker.mask(ColourSpec.model_validate(colour), cv2.split(rgb), hsv) > 0].astype(float)


def _hue_gap(a: float, b: float) -> float:
    return abs((a - b + HUE_CIRCLE / 2) % HUE_CIRCLE - HUE_CIRCLE / 2)


@pytest.mark.parametrize("left_width", [0.1, 0.2, 0.04])
def test_a_red_object_that_wraps_the_hue_circle_is_reported_near_0_not_90(left_width: float) -> None:
    cam = camera()
    tracker = Tracker(config([{"name": "red", "colour": RED_HSV}], cam=cam))
    rgb, depth = cam.render(_two_tone(ORANGE_RED, CRIMSON, left_width))
    (red,) = tracker.process(rgb, depth)
    f = red.as_dict()
    pixels = _hue_pixels(rgb, RED_HSV)
    assert red.valid and abs(f["area"] - pixels.size) < 0.02 * pixels.size       # the whole two-tone blob
    assert _hue_gap(pixels.mean(), 0.0) > 40                                      # what a plain mean says
    assert _hue_gap(f["hue"], 0.0) < 4 and 0 <= f["hue"] < HUE_CIRCLE
    assert _hue_gap(f["hue"], circmean(pixels, high=HUE_CIRCLE)) < 0.1
    assert abs(f["hue_spread"] - circstd(pixels, high=HUE_CIRCLE)) < 0.1 and 1 < f["hue_spread"] < 5


def test_a_flat_red_on_the_far_side_of_the_circle_keeps_its_hue() -> None:
    cam = camera()
    tracker = Tracker(config([{"name": "red", "colour": RED_HSV}], cam=cam))
    rgb, depth = cam.render(_ball(CRIMSON))
    f = tracker.process(rgb, depth)[0].as_dict()
    assert abs(f["hue"] - 176) < 1e-6 and f["hue_spread"] < 1e-6


@pytest.mark.parametrize("prims,hsv", [(_ball(YELLOW), YELLOW_HSV), (_ball((0, 200, 0)), GREEN_HSV),
                                       (_ball(BLUE), BLUE_HSV),
                                       (_two_tone((60, 200, 0), (0, 200, 60), 0.1), GREEN_HSV)],
                         ids=["yellow", "green", "blue", "two greens"])
def test_colours_that_do_not_wrap_keep_their_plain_mean_hue(prims: list[Primitive], hsv: dict) -> None:
    cam = camera()
    tracker = Tracker(config([{"name": "o", "colour": hsv}], cam=cam))
    rgb, depth = cam.render(prims)
    f = tracker.process(rgb, depth)[0].as_dict()
    pixels = _hue_pixels(rgb, hsv)
    assert abs(f["hue"] - pixels.mean()) < 0.5            # a 20-step two-tone: within half a step
    assert abs(f["hue_spread"] - circstd(pixels, high=HUE_CIRCLE)) < 0.1


UNITS = {"u": "px", "v": "px", "X": "mm", "Y": "mm", "Z": "mm", "area": "px2", "hue": "hue",
         "hue_spread": "hue", "saturation": "1/255", "value": "1/255", "angle": "deg",
         "bx": "px", "by": "px", "bw": "px", "bh": "px"}


def test_every_published_feature_has_its_unit() -> None:
    cam = camera()
    derived = [{"name": "dx", "op": "diff", "a": "m.X", "b": "n.X"},
               {"name": "d", "op": "distance", "a": "m", "b": "n"},
               {"name": "dh", "op": "absdiff", "a": "m.hue", "b": "n.hue"},
               {"name": "a", "op": "value", "a": "m.angle"}]
    tracker = Tracker(config([{"name": "m", "colour": YELLOW_HSV}, {"name": "n", "colour": BLUE_HSV}],
                             surfaces=[{"name": "wall", "bare": GREY_HSV, "paint": BLUE_HSV}],
                             derived=[{"name": "pair", "features": derived}], cam=cam))
    rgb, depth = cam.render(wall({1}) + [Primitive("sphere", np.array([0.05]), pose(0.9, 0.0, 0.8), YELLOW)])
    obs = {o.name: o for o in tracker.process(rgb, depth)}
    assert all(o.valid for o in obs.values())
    assert dict(zip(obs["m"].names, obs["m"].units)) == UNITS
    assert set(UNITS) == {n for n, _ in BLOB_FEATURES} | set("XYZ")                    # every feature there is
    assert obs["wall"].units == ("%",) and obs["pair"].units == ("mm", "mm", "hue", "deg")
    assert all(u and not any(c.isspace() for c in u) for o in obs.values() for u in o.units)   # info.log: by spaces


def test_the_shipped_configs_publish_x_y_z_as_the_planner_names_them_with_a_unit_each() -> None:
    for path in sorted(CONFIGS.glob("*.yaml")):
        cfg = load_config(path)
        named = [cfg.feature_names(o) for o in cfg.objects] + [cfg.derived_names(d) for d in cfg.derived]
        assert all(len(names) == len(units) and all(units) for names, units in named), path.name
        assert not {"x", "y", "z"} & {n for names, _ in named for n in names}, path.name
    blocks = load_config(CONFIGS / "blocks.yaml")
    names, units = blocks.derived_names(blocks.derived[0])
    assert names[:6] == ("x1", "y1", "z1", "x2", "y2", "z2") and len(names) == 13 and units == ("mm",) * 13
    rotate = load_config(CONFIGS / "rotate.yaml")
    assert rotate.feature_names(rotate.objects[0]) == (("X", "Y", "Z", "angle"), ("mm", "mm", "mm", "deg"))


def test_lower_case_x_y_z_in_a_config_are_read_as_x_y_z(tmp_path: Path) -> None:
    path = tmp_path / "old.yaml"
    path.write_text("objects:\n  - {name: red, colour: {algorithm: redMinusGreen}, features: [x, y, z, area]}\n"
                    "  - {name: green, colour: {algorithm: greenMinusRed}}\n"
                    "derived:\n  - {name: pair, features: [{name: dx, op: diff, a: red.x, b: green.X}]}\n")
    cfg = load_config(path)
    assert cfg.feature_names(cfg.objects[0]) == (("X", "Y", "Z", "area"), ("mm", "mm", "mm", "px2"))
    assert (cfg.derived[0].features[0].a, cfg.derived_names(cfg.derived[0])) == ("red.X", (("dx",), ("mm",)))
    path.write_text("objects: [{name: red, colour: {algorithm: redMinusGreen}, features: [x, X]}]\n")
    with pytest.raises(ConfigError, match=r"old.yaml:1: objects\[0\]\.features: .*\['X'\] listed twice"):
        load_config(path)


def test_a_derived_difference_of_features_in_different_units_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "mixed.yaml"
    path.write_text("objects: [{name: red, colour: {algorithm: redMinusGreen}}]\n"
                    "derived: [{name: pair, features: [{name: q, op: diff, a: red.X, b: red.hue}]}]\n")
    with pytest.raises(ConfigError, match=r"pair\.q: red\.X and red\.hue have different units \(mm and hue\)"):
        load_config(path)
