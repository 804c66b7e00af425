"""Recordings read as the recorder leaves them (`<dir>/<action>/<NNN>/<key>/data.log` + `info.log`,
written here by the recorder's own `StreamWriter`): by `cgda select/learn/recognize`, by the planner's
`learn` through `cgda plan learn`, and several streams of one demonstration merged by timestamp; a
recording not closed at the end of its demonstration is skipped, a foreign datadumper log is complete."""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from modules.cli import app
from modules.recorder.dump import Sample, StreamWriter
from shared.cgda.data import (DataError, DataWarning, Demonstration, Feature, Recording, demonstration_files,
                              read_demonstration, read_demonstrations, read_streams, recording_state)
from shared.cgda.synthetic import actions

pytestmark = pytest.mark.timeout(60)
MARKER = "tracker/marker/features"
SCENE = "teoSim/scene"
# units as the old tracker gave them: empty but for one feature
OLD_UNITS = ("", "", "", "", "", "", "", "deg")


def record(demo_folder: Path, key: str, demo: Demonstration, t0: float = 1.7e9,
           schema: str = "cgda.Features/1", units: tuple[str, ...] | None = None, ended: bool = True) -> Path:
    """One stream of one demonstration, written by the recorder's writer (closed as `stop` closes
    it, or as a recorder quitting mid-demonstration does when not `ended`)."""
    names = demo.feature_names
    units = tuple(f.unit for f in demo.features) if units is None else units

    def sample(i: int) -> Sample:
        return Sample(schema, demo.values[i], names, units, "marker", float(t0 + demo.t[i]))

    writer = StreamWriter(demo_folder.joinpath(*key.split("/")), key, sample(0))
    for i in range(len(demo.t)):
        writer.write(i, sample(i))
    writer.close(ended)
    return demo_folder.joinpath(*key.split("/"), "data.log")


def killed(data: Path) -> Path:
    """`data` as a SIGKILL leaves it: its info.log written up to the begin marker, no further."""
    info = data.parent / "info.log"
    lines = info.read_text().splitlines(keepends=True)
    begin = next(i for i, line in enumerate(lines) if line.startswith("begin: "))
    info.write_text("".join(lines[:begin + 1]))
    return data


@pytest.fixture(scope="module")
def clean():
    return actions(seed=0)["CLEAN"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, clean) -> Path:
    """A recorded CLEAN action: 7 demonstrations of the tracker's 8 features (old partial units)
    and, on a clock 100 s ahead and at 10 Hz, the scene's % painted."""
    action = tmp_path_factory.mktemp("demos") / "clean"
    for k, demo in enumerate(clean, 1):
        record(action / f"{k:03d}", MARKER, demo, units=OLD_UNITS)
        t = np.arange(0.0, demo.duration, 0.1)
        painted = Demonstration(t, np.linspace(0, 50 + k, len(t)), (Feature("painted", "%"),), "painted")
        record(action / f"{k:03d}", SCENE, painted, t0=1.7e9 + 100.0, schema="cgda.SceneState/1")
    return action


def test_a_recorded_folder_gives_one_data_log_per_demonstration_and_no_info_log(recorded, clean):
    only_marker = recorded.parent / "marker-only"
    for k, demo in enumerate(clean[:3], 1):
        record(only_marker / f"{k:03d}", MARKER, demo)
    files = demonstration_files([only_marker])
    assert files == [only_marker / f"{k:03d}" / MARKER / "data.log" for k in (1, 2, 3)]
    assert demonstration_files([only_marker / "002"]) == [files[1]]          # one demonstration's folder
    with pytest.raises(DataError, match=rf"001: 2 recorded streams \({SCENE}, {MARKER}\); .*--streams"):
        demonstration_files([recorded])
    loose = recorded.parent / "loose"
    loose.mkdir()
    for name in ("d-10.log", "d-9.log", "info.log", "notes.md"):
        (loose / name).write_text("0 1 2\n1 2 3\n")
    assert [f.name for f in demonstration_files([loose])] == ["d-9.log", "d-10.log"]


def test_partial_units_of_an_old_tracker_recording_are_read_by_position_with_a_warning(recorded, clean, tmp_path):
    data = recorded / "001" / MARKER / "data.log"
    assert "units:        deg" in (data.parent / "info.log").read_text()  # seven empty units, then deg
    with pytest.warns(UserWarning, match=r"info\.log: 1 unit\(s\) for 8 names; read as angle \[deg\], the rest "
                                         r"without a unit"):
        demo = read_demonstration(data)
    assert demo.feature_names == clean.feature_names and [f.unit for f in demo.features] == list(OLD_UNITS)
    copy = tmp_path / "data.log"
    copy.write_bytes(data.read_bytes())
    (tmp_path / "info.log").write_text("names: X Y Z area H S V angle\nunits: mm\n")   # positions lost
    with pytest.warns(UserWarning, match=r"1 unit\(s\) for 8 names; read as no units"):
        assert {f.unit for f in read_demonstration(copy).features} == {""}


def test_cgda_learn_and_recognize_on_a_recorded_folder_with_its_streams_merged(recorded, tmp_path):
    streams = ["--streams", f"{MARKER},{SCENE}"]
    result = CliRunner().invoke(app, ["learn", str(recorded), *streams, "--name", "CLEAN",
                                      "--library", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    model = json.loads(result.stdout)
    scored = {f["name"] for f in model["provenance"]["feature_scores"] + model["provenance"]["discarded_features"]}
    assert scored == {f"{MARKER}/{n}" for n in ("X", "Y", "Z", "area", "H", "S", "V", "angle")} | {f"{SCENE}/painted"}
    assert len(model["provenance"]["demonstrations"]) >= 5
    assert model["provenance"]["demonstrations"][0] == f"{recorded.as_posix()}/001/*/data.log"
    assert f"stream {SCENE} starts +100.0 s from the others' clock" in result.stderr     # one warning per demo
    assert result.stderr.count("read as angle [deg]") == 7
    query = f"{recorded}/007/data.log"                   # FOLDER/NAME: that file of each stream
    ranked = CliRunner().invoke(app, ["recognize", query, *streams, "--library", str(tmp_path), "--json"])
    assert ranked.exit_code == 0, ranked.output
    assert [r["action"] for r in json.loads(ranked.stdout)["ranking"]] == ["CLEAN"]
    missing = CliRunner().invoke(app, ["select", str(recorded), "--streams", f"{MARKER},teoSim/leftArm"])
    assert missing.exit_code == 2
    assert "no stream folder(s) ['tracker/marker/features', 'teoSim/leftArm'], nor sub-folders" in missing.stderr


def test_the_planner_learns_from_a_recorded_folder(bus, recorded, clean, tmp_path):
    marker_only = tmp_path / "clean"
    for k, demo in enumerate(clean, 1):
        record(marker_only / f"{k:03d}", MARKER, demo.select(["X", "Y", "Z"]))
    bus.spawn("-m", "modules.cgda_planner", "--name", "planner", "--library", str(tmp_path / "library"),
              "--runs", str(tmp_path / "runs"), name="planner", ready_timeout=20)
    where = ["--connect", bus.endpoint, "--namespace", bus.namespace]
    done = CliRunner().invoke(app, ["plan", "learn", "CLEAN", str(marker_only), *where])
    assert done.exit_code == 0, done.output
    learned = json.loads(done.stdout)
    assert learned["features"] == ["X", "Y", "Z"]                 # the feature selector skipped, as in cgda learn
    assert learned["skipped"] and "with 3 features (X, Y, Z)" in learned["skipped"][0]
    assert len(learned["kept"]) + len(learned["discarded"]) == 7
    assert all(f.endswith("/tracker/marker/features/data.log") for f in learned["kept"])


def test_a_demonstration_with_one_stream_not_closed_is_skipped_by_name_unless_kept(clean, tmp_path):
    action = tmp_path / "clean"
    for k, demo in enumerate(clean[:4], 1):
        record(action / f"{k:03d}", MARKER, demo, ended=k != 3)                # 003: the recorder quit mid-way
        t = np.arange(0.0, demo.duration, 0.1)
        painted = Demonstration(t, np.linspace(0, 50 + k, len(t)), (Feature("painted", "%"),), "painted")
        scene = record(action / f"{k:03d}", SCENE, painted, schema="cgda.SceneState/1")
    open_scene = killed(action / "002" / SCENE / "data.log")
    assert recording_state(scene) is Recording.COMPLETE and recording_state(open_scene) is Recording.OPEN
    assert recording_state(action / "003" / MARKER / "data.log") is Recording.INTERRUPTED
    with pytest.warns(DataWarning) as caught:
        merged = read_streams([action], [MARKER, SCENE], format="yarp")
    assert [d.source for d in merged] == [f"{(action / n).as_posix()}/*/data.log" for n in ("001", "004")]
    cut = [str(w.message) for w in caught if "incomplete" in str(w.message)]
    assert cut == [f"{(action / '002').as_posix()}/*/data.log: incomplete recording ({open_scene}: never closed "
                   f"by the recorder: it was killed, or is still recording); skipped (--include-incomplete keeps it)",
                   f"{(action / '003').as_posix()}/*/data.log: incomplete recording ({action / '003' / MARKER}"
                   f"/data.log: the recorder was stopped before its demonstration ended); skipped "
                   f"(--include-incomplete keeps it)"]
    with pytest.warns(DataWarning, match="kept"):
        assert len(read_streams([action], [MARKER, SCENE], format="yarp", include_incomplete=True)) == 4
    with pytest.warns(DataWarning), pytest.raises(DataError, match=r"no complete recordings among the 1 given "
                                                                    r"\(all incomplete: .*002.*\); --include-"):
        read_demonstrations([open_scene])
    (tmp_path / "info.log").write_text("begin: 1.0\nend: maybe\n")
    with pytest.raises(DataError, match=r"info.log: end: 'maybe'; expected complete or interrupted"):
        recording_state(tmp_path / "data.log")


def test_foreign_datadumper_logs_without_markers_read_as_complete(icra2018, clean, tmp_path):
    foreign = [f for action in ("iron", "paint") for f in sorted((icra2018 / action).rglob("data-*.log"))]
    assert foreign and {recording_state(f) for f in foreign} == {Recording.FOREIGN}
    port = tmp_path / "port"                                   # YARP's own datadumper: info.log, no markers
    port.mkdir()
    data = port / "data.log"
    demo = clean[0]
    data.write_text("".join(f"{i} {1.5e9 + t:.6f} {v:.6f}\n" for i, (t, v) in enumerate(zip(demo.t, demo.values[:, 0]))))
    (port / "info.log").write_text("Type: Bottle;\n[1.5e9] /tracker:o [connected]\n[1.6e9] /tracker:o [disconnected]\n")
    assert recording_state(data) is Recording.FOREIGN
    with warnings.catch_warnings():
        warnings.simplefilter("error")                          # no warning: nothing skipped, nothing said
        assert len(read_demonstrations(foreign[:2])) == 2 and len(read_demonstrations([data])) == 1
