"""The real TEO demonstrations of ../shared/datasets/icra2018 (skipped when absent)."""
import json
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

from modules.cli import app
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


STREAMS = "jr3,paintSquaresOnScreen,teo/leftArm,teo/rightArm"


@pytest.mark.parametrize("action, period", [("iron", 3), ("paint", 10)])
def test_cgda_learn_with_dmf_succeeds_on_every_leave_one_out_fold(icra2018, tmp_path, action, period):
    """3 of 4 demonstrations per fold; where the filter keeps one of three, the best-scoring
    other is kept back with a warning (iron without demonstration 1), or it fails with --strict."""
    kept_back = {}
    for out in range(1, 5):
        fold = [str(icra2018 / action / f"reduced-data-{k}.csv") for k in range(1, 5) if k != out]
        args = ["learn", *fold, "--streams", STREAMS, "--name", f"{action}-{out}", "--library", str(tmp_path),
                "--period", str(period), "--interval-rule", "lab"]
        result = CliRunner().invoke(app, [*args, "--json"])
        assert result.exit_code == 0, f"fold without {out}: {result.output}"
        model = json.loads(result.stdout)
        assert len(model["provenance"]["demonstrations"]) == 2 and model["features"]
        kept_back[out] = [line for line in result.stderr.splitlines() if "kept back" in line]
        assert result.stderr.count("stream jr3 starts -6") == 3, result.stderr      # its clock, reported
        if kept_back[out]:
            strict = CliRunner().invoke(app, [*args, "--strict"])
            assert strict.exit_code == 2
            assert "demonstration selection: the filter keeps 1 of 3" in strict.stderr
    assert [k for k, lines in kept_back.items() if lines] == ([1] if action == "iron" else [])


def test_one_demonstration_s_arm_and_painted_streams_merged_from_the_command_line(icra2018):
    result = CliRunner().invoke(app, ["select", str(icra2018 / "paint"), "--streams",
                                      "teo/rightArm,paintSquaresOnScreen", "--pattern", "reduced-data-*.csv",
                                      "--json"])
    assert result.exit_code == 0, result.output
    selection = json.loads(result.stdout)
    assert [d["source"] for d in selection["demonstrations"]] == [
        f"{(icra2018 / 'paint').as_posix()}/*/reduced-data-{k}.csv" for k in range(1, 5)]
    assert {f["name"] for f in selection["features"]} == {f"teo/rightArm/col{i}" for i in range(7)} | {
        "paintSquaresOnScreen/col0"}
    assert "reduced-data-2.csv and" in result.stderr and "are identical" in result.stderr   # the copied recording
