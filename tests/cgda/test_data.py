import warnings

import numpy as np
import pytest

from shared.cgda.data import (DataError, DataWarning, Demonstration, DemonstrationSet, Feature,
                              align_streams, parse_columns, read_demonstration,
                              read_demonstrations, read_yarp_log)
from shared.cgda.dmf import DemonstrationSelector, FeatureSelector
from shared.cgda.generalization import Generalizer
from shared.cgda.synthetic import block_moving

from .conftest import write_lab, write_yarp


@pytest.fixture
def demo() -> Demonstration:
    return block_moving(seed=3)[0]


def test_yarp_lab_and_csv_read_the_same_values(tmp_path, demo):
    yarp = read_demonstration(write_yarp(tmp_path / "d.log", demo))
    lab = read_demonstration(write_lab(tmp_path / "d.txt", demo))
    csv = tmp_path / "d.csv"
    header = "t," + ",".join(f"{f.name} [mm]" for f in demo.features)
    np.savetxt(csv, np.column_stack([demo.t, demo.values]), fmt="%.6f", delimiter=",",
               header=header, comments="")
    from_csv = read_demonstration(csv)
    for d in (yarp, lab, from_csv):
        np.testing.assert_allclose(d.values, demo.values, atol=1e-6)
        np.testing.assert_allclose(d.t - d.t[0], demo.t - demo.t[0], atol=1e-6)
    assert yarp.feature_names[:2] == ("col0", "col1")
    assert from_csv.feature_names == demo.feature_names
    assert from_csv.features[0].unit == "mm"


def test_columns_by_index_and_by_name(tmp_path, demo):
    path = write_yarp(tmp_path / "d.log", demo)
    picked = read_demonstration(path, "yarp", parse_columns("12,0"))
    assert picked.feature_names == ("col12", "col0")
    np.testing.assert_allclose(picked.values[:, 0], demo.values[:, 12], atol=1e-6)
    assert read_demonstration(path, "yarp", ["col3"]).values.shape == (len(demo.t), 1)
    with pytest.raises(DataError, match=r"d\.log: column 13 out of range"):
        read_demonstration(path, "yarp", [13])
    with pytest.raises(DataError, match="no column named 'x9'"):
        read_demonstration(path, "yarp", ["x9"])


@pytest.mark.parametrize("text, message", [
    ("", r"bad\.log: empty file"),
    ("0 1 2 3\n0.1 1 2\n", r"bad\.log:2: 3 columns, but line 1 has 4"),
    ("0 1 2 3\n0.1 1 nan 3\n", r"bad\.log:2: column 2 is nan"),
    ("0 1 2 3\n0.1 1 x 3\n", r"bad\.log:2: 'x' is not a number"),
    ("0.0 1\n", r"bad\.log: 1 sample\(s\)"),
    ("0.5 1\n0.2 2\n", r"bad\.log: time goes backwards at sample 1"),
])
def test_bad_files_name_the_file_and_line(tmp_path, text, message):
    path = tmp_path / "bad.log"
    path.write_text(text)
    with pytest.raises(DataError, match=message):
        read_demonstration(path, "lab")


def test_bad_csv_names_the_line(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,x\n0,1\n1,2,3\n")
    with pytest.raises(DataError, match=r"bad\.csv:3: 3 fields, header has 2"):
        read_demonstration(path)
    path.write_text("t,x\n")
    with pytest.raises(DataError, match=r"bad\.csv: header only"):
        read_demonstration(path)


def test_different_feature_sets_name_the_odd_file(tmp_path, demo):
    a = write_lab(tmp_path / "a.txt", demo)
    b = write_lab(tmp_path / "b.txt", demo.select(demo.feature_names[:5]))
    with pytest.raises(DataError, match=r"b\.txt: features .* differ from .*/a\.txt"):
        read_demonstrations([a, b])


def test_a_single_demonstration_is_refused_naming_the_file(tmp_path, demo):
    one = read_demonstrations([write_lab(tmp_path / "only.txt", demo)])
    for step in (DemonstrationSelector(), FeatureSelector(), Generalizer()):
        with pytest.raises(DataError, match=r"at least \d demonstrations; got 1 \(.*only\.txt\)"):
            step.fit(one)


def test_identical_demonstrations_are_reported(demo):
    copy = Demonstration(demo.t, demo.values, demo.features, "copy")
    with pytest.warns(DataWarning, match=r"synthetic:block-moving/1 and copy are identical"):
        DemonstrationSet([demo, copy])


def test_streams_on_different_clocks_are_aligned_on_their_own_starts():
    t_arm = np.arange(0, 10.0, 0.02)        # 50 Hz, host clock
    t_force = np.arange(0, 10.0, 0.016)     # 62.5 Hz, a clock 600 s behind
    arm = Demonstration(t_arm + 1000.0, np.sin(t_arm)[:, None], (Feature("x", "m"),), "arm")
    force = Demonstration(t_force + 400.0, np.cos(t_force)[:, None], (Feature("f", "N"),),
                          "force")
    with pytest.warns(DataWarning, match=r"stream force starts -600\.0 s"):
        merged = align_streams({"arm": arm, "force": force}, period=0.04, source="demo 1")
    assert merged.feature_names == ("arm/x", "force/f")
    np.testing.assert_allclose(merged.values[:, 0], np.sin(merged.t), atol=1e-3)
    np.testing.assert_allclose(merged.values[:, 1], np.cos(merged.t), atol=1e-3)
    assert merged.t[-1] <= min(arm.duration, force.duration)


def test_aligned_streams_without_defects_raise_no_warning():
    t = np.arange(0, 5.0, 0.02)
    a = Demonstration(t, t[:, None], (Feature("a"),), "a")
    b = Demonstration(t + 0.01, -t[:, None], (Feature("b"),), "b")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        merged = align_streams({"a": a, "b": b})
    assert merged.values.shape[1] == 2


def _recorded(folder, demo, names: str, units: str):
    """A demonstration as the recorder leaves it: data.log and an info.log beside it."""
    folder.mkdir(parents=True)
    data = write_yarp(folder / "data.log", demo.select(demo.feature_names[:3]))
    (folder / "info.log").write_text(f"Type: Bottle;\n[1.0] tracker/red/features [connected]\n"
                                     f"key: tracker/red/features\nschema: cgda.Features/1\nobject: red\n"
                                     f"names: {names}\nunits: {units}\n[2.0] tracker/red/features "
                                     f"[disconnected]\nsamples: {len(demo.t)}\n")
    return data


def test_yarp_logs_take_names_and_units_from_the_info_log_beside_them(tmp_path, demo):
    data = _recorded(tmp_path / "001", demo, "X Y Z", "mm mm mm")
    read = read_demonstration(data)
    assert read.feature_names == ("X", "Y", "Z") and [f.unit for f in read.features] == ["mm"] * 3
    np.testing.assert_allclose(read.values, demo.values[:, :3], atol=1e-6)
    by_index = read_demonstration(data, "yarp", parse_columns("2,0"))
    by_name = read_demonstration(data, "yarp", parse_columns("Z,X"))
    assert by_index.feature_names == by_name.feature_names == ("Z", "X")
    np.testing.assert_array_equal(by_index.values, by_name.values)
    with pytest.raises(DataError, match=r"no column named 'col0'; columns are \['X', 'Y', 'Z'\]"):
        read_demonstration(data, "yarp", ["col0"])
    log = read_yarp_log(data)
    assert (log.info["key"], log.info["object"], log.info["samples"]) == ("tracker/red/features", "red",
                                                                          str(len(demo.t)))


def test_an_info_log_that_does_not_fit_its_data_is_named(tmp_path, demo):
    data = _recorded(tmp_path / "001", demo, "X Y", "mm mm")
    with pytest.raises(DataError, match=r"001/info\.log: 2 names / 2 units for 3 value columns in .*001/data\.log"):
        read_demonstration(data)


def test_a_cut_last_line_is_dropped_with_a_warning_but_a_bad_whole_line_is_refused(tmp_path):
    path = tmp_path / "d.log"
    path.write_text("0 1.0 5 6\n1 1.5 6 7\n2 2.0 7 8\n3 2.5 8")                # a crash while writing line 4
    with pytest.warns(DataWarning, match=r"d\.log:4: last line is cut short"):
        assert read_demonstration(path).values.tolist() == [[5, 6], [6, 7], [7, 8]]
    path.write_text("0 1.0 5 6\n1 1.5 6 7\n2 2.0 7 8")                         # whole, only no end of line
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(read_demonstration(path).t) == 3
    path.write_text("0 1.0 5 6\n1 1.5 6 7\n3 2.5 8\n")
    with pytest.raises(DataError, match=r"d\.log:3: 3 columns, but line 1 has 4"):
        read_demonstration(path)
