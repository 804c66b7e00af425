"""The real TEO demonstrations of ../shared/datasets/icra2018 (skipped when absent)."""
import warnings

import numpy as np
import pytest

from shared.cgda.data import DataWarning, read_stream_folders
from shared.cgda.generalization import Generalizer

NAMES = {"jr3": ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"], "paintSquaresOnScreen": ["painted"],
         "teo/leftArm": ["X", "Y", "Z", "ax", "ay", "az", "angle"],
         "teo/rightArm": ["X", "Y", "Z", "ax", "ay", "az", "angle"]}
UNITS = {"jr3": ["N"] * 3 + ["N·m"] * 3, "paintSquaresOnScreen": ["%"],
         "teo/leftArm": ["m"] * 6 + ["deg"], "teo/rightArm": ["m"] * 6 + ["deg"]}


def _load(root, action):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        demos = read_stream_folders(root / action, "reduced-data-*.csv", names=NAMES,
                                    units=UNITS)
    return demos, [str(w.message) for w in caught if issubclass(w.category, DataWarning)]


@pytest.mark.parametrize("action, durations", [("iron", [38, 35, 19, 14.5]),
                                               ("paint", [112, 86, 86, 88])])
def test_loads_aligns_and_generalizes(icra2018, action, durations):
    demos, messages = _load(icra2018, action)
    assert len(demos) == 4 and len(demos.features) == 21
    assert "teo/rightArm/X" in demos.feature_names and "jr3/Fz" in demos.feature_names
    np.testing.assert_allclose(demos.durations, durations, atol=1.5)
    # jr3 runs on a clock ~609 s behind the arm and paint streams: reported, not fatal
    offsets = [m for m in messages if "stream jr3 starts -6" in m]
    assert len(offsets) == 4, messages
    model = Generalizer(period=3 if action == "iron" else 10, interval_rule="lab"
                        ).fit(demos, action).model_
    assert len(model.times) == int(np.mean(np.ceil(demos.durations))) // model.provenance \
        .parameters["generalization"]["period"]
    assert np.isfinite(model.sample(50)).all()
    painted = model.feature_names.index("paintSquaresOnScreen/painted")
    if action == "paint":
        assert model.points[-1, painted] > model.points[0, painted]  # the wall gets painted


def test_paint_reports_the_copied_right_arm_recording(icra2018):
    _, messages = _load(icra2018, "paint")
    assert any("reduced-data-2.csv and" in m and "reduced-data-3.csv are identical" in m
               for m in messages), messages
    assert any("stream teo/rightArm lasts" in m for m in messages), messages
