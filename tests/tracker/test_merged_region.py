"""`merge: true`: the painted region's centroid over every piece, as when an arm hides its middle."""
from __future__ import annotations

import numpy as np
import pytest

from modules.camera_tracker.config import TrackerConfig
from modules.camera_tracker.tracker import Tracker
from shared.sim.camera import Primitive

from .rendered import BLUE_HSV, camera, config, pose, wall


def test_merged_region_centroid_spans_every_piece() -> None:
    cam = camera()
    arm = Primitive("box", np.array([0.05, 0.9, 0.05]), pose(1.0, 0.0, 0.8), (90, 90, 90))   # in front
    rgb, depth = cam.render(wall({0, 3, 12, 15}) + [arm])    # the four corners: four separate pieces
    paint = {"name": "paint", "colour": BLUE_HSV, "features": ["Y", "Z"], "min_area": 50}
    merged = Tracker(config([{**paint, "merge": True}], cam=cam)).process(rgb, depth)[0]
    largest = Tracker(config([paint], cam=cam)).process(rgb, depth)[0]
    centre_mm = np.array([0.0, 800.0])                       # the wall's centre (y, z) in the root frame
    assert merged.valid and np.allclose(merged.values, centre_mm, atol=15)
    assert np.linalg.norm(largest.values - centre_mm) > 200  # one corner only: why merge exists


def test_merge_with_several_blobs_is_refused() -> None:
    with pytest.raises(ValueError, match="merge makes one region"):
        TrackerConfig.model_validate({"objects": [{"name": "p", "colour": BLUE_HSV, "merge": True, "blobs": 2}]})
