"""The camera part of the summary: errors against the generalized trajectory and against the
dynamic simulation, with a missed feature kept as None (valid JSON), never as a number."""
import json

import numpy as np

from modules.cgda_planner.job import camera_summary


def test_camera_errors_per_point_and_max_with_a_missed_feature():
    target = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [20.0, 0.0, 0.0]])
    performed = target + [1.0, 0.0, 0.0]
    camera = performed + [[0.0, 3.0, 4.0], [0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]]
    out = camera_summary(camera, target, performed, ["X", "Y", "Z"])
    json.dumps(out, allow_nan=False)
    assert out["camera"][2] == [None, 0.0, 0.0] and out["camera_missed"] == 1
    assert out["camera_measurement_error"] == [5.0, 0.0, None] and out["camera_measurement_max_error"] == 5.0
    assert out["camera_error"][:2] == [np.sqrt(1 + 25), 1.0] and out["camera_error"][2] is None
    assert out["camera_measurement_max_by_feature"] == {"X": 0.0, "Y": 3.0, "Z": 4.0}
