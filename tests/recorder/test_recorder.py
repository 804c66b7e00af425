"""Recorder and player between real processes: record → replay → record is identical, the icra2018
logs replay with their timing, a crash leaves whole lines, bad samples are dropped and counted, a
demonstration cut by SIGKILL or Ctrl-C is read as incomplete and skipped, a second run does not mix
into the first's folder."""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from modules.cli import app
from modules.recorder.playback import Schedule, read_demonstration
from shared.bus import RpcError
from shared.contracts.board import JointState
from shared.contracts.tracker import Features
from shared.cgda.data import DataError, DataWarning, Recording, recording_state
from shared.cgda.data import read_demonstration as cgda_read
from shared.cgda.synthetic import actions
from tests.support import wait_until

pytestmark = pytest.mark.timeout(60)
ICRA = Path(__file__).resolve().parents[2] / ".." / "shared" / "datasets" / "icra2018"


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def _columns(path: Path) -> np.ndarray:
    """The timestamp and value columns (the id column is the sender's sequence number)."""
    return np.array([[float(x) for x in line.split()[1:]] for line in _lines(path)])


def test_record_replay_record_gives_identical_values(bus, tmp_path: Path) -> None:
    first, second = tmp_path / "first", tmp_path / "second"
    bus.spawn("-m", "modules.recorder", "--key", "tracker/*/features", "--key", "teoSim/hw/leftArm/state",
              "--dir", str(first), "--action", "clean", name="recorder")
    node = bus.node()
    rpc = node.client("recorder/rpc")
    marker = node.publisher("tracker/marker/features", Features, latched=False)
    arm = node.publisher("teoSim/hw/leftArm/state", JointState, latched=False)
    assert marker.wait_matching(5) and arm.wait_matching(5)
    folder = Path(rpc.call("start"))
    assert folder == first / "clean" / "001"
    rng = np.random.default_rng(1)
    t0 = 1_700_000_000.0
    for i in range(40):
        xyz = rng.normal(size=3) * 100 + [500, 0, 200]
        marker.put(Features(object="marker", names=["x", "y", "z"], units=["mm"] * 3, values=xyz,
                                valid=i % 10 != 5, stamp=t0 + i / 30 + 1e-7 * rng.random()))
        if i % 3 == 0:
            arm.put(JointState(names=[f"j{k}" for k in range(6)], position=rng.normal(size=6) * 30,
                                   stamp=t0 + i / 30))
        time.sleep(0.005)
    data = folder / "tracker" / "marker" / "features" / "data.log"
    assert wait_until(lambda: len(_lines(data)) == 36, 5)          # 4 invalid samples are not numbers
    reply = rpc.call("stop")
    assert reply["samples"] == {"tracker/marker/features": 36, "teoSim/hw/leftArm/state": 14}
    info = (data.parent / "info.log").read_text()
    assert "Type: Bottle;" in info and "names: x y z" in info and "invalid: 4" in info
    demo = cgda_read(data)                                          # what `cgda learn` reads, as it is
    assert demo.values.shape == (36, 3)
    assert demo.feature_names == ("x", "y", "z") and {f.unit for f in demo.features} == {"mm"}

    # replay at 4× onto the same keys into a second recorder
    bus.spawn("-m", "modules.recorder", "--name", "again", "--key", "tracker/*/features", "--key",
              "teoSim/hw/leftArm/state", "--dir", str(second), "--action", "clean", "--start", name="again")
    player = bus.spawn("-m", "modules.recorder.player", str(folder), "--speed", "4", "--exit-at-end",
                       name="player")
    assert player.wait(timeout=20) == 0
    again = node.client("again/rpc")
    assert wait_until(lambda: sum(again.call("status")["samples"].values()) == 50, 5)
    again.call("stop")
    for stream in ("tracker/marker/features", "teoSim/hw/leftArm/state"):
        a, b = first / "clean" / "001" / stream / "data.log", second / "clean" / "001" / stream / "data.log"
        assert np.array_equal(_columns(a), _columns(b)), stream
        assert [line.split()[1:] for line in _lines(a)] == [line.split()[1:] for line in _lines(b)]
    # a demonstrator showing several actions names each one's folder; a bad name fails before stopping
    assert Path(rpc.call("start", "move")) == first / "move" / "001"
    with pytest.raises(RpcError, match="action name"):
        rpc.call("next", "no/such")
    assert rpc.call("status")["recording"] == str(first / "move" / "001")
    rpc.call("stop")


def test_the_icra2018_logs_replay_with_their_timing(bus) -> None:
    if not ICRA.is_dir():
        pytest.skip(f"icra2018 data set not found at {ICRA} (it sits beside the project as ../shared)")
    streams = read_demonstration(ICRA / "iron", number=4)
    assert {s.key for s in streams} == {"jr3", "paintSquaresOnScreen", "teo/leftArm", "teo/rightArm"}
    arm = next(s for s in streams if s.key == "teo/leftArm")
    node = bus.node()
    got: list[tuple[float, Features]] = []
    node.subscriber("play/teo/leftArm", Features, latched=False,
                    on_message=lambda m: got.append((time.monotonic(), m)))
    speed = 10.0
    player = bus.spawn("-m", "modules.recorder.player", str(ICRA / "iron"), "--number", "4", "--speed",
                       str(speed), "--key-prefix", "play", "--exit-at-end", name="player")
    assert player.wait(timeout=30) == 0
    assert wait_until(lambda: len(got) >= len(arm.t), 3)
    assert len(got) == len(arm.t)
    assert got[0][1].names == [f"col{i}" for i in range(7)] and got[0][1].object == "leftArm"
    assert np.array_equal(got[-1][1].values, arm.values[-1]) and got[-1][1].stamp == arm.t[-1]
    played = got[-1][0] - got[0][0]
    recorded = (arm.t[-1] - arm.t[0]) / speed
    assert abs(played - recorded) < 0.1 * recorded + 0.05, (played, recorded)


def test_a_killed_recorder_leaves_whole_lines_and_loses_at_most_the_last_sample(bus, tmp_path: Path) -> None:
    proc = bus.spawn("-m", "modules.recorder", "--key", "tracker/m/features", "--dir", str(tmp_path),
                     "--start", name="recorder")
    node = bus.node()
    pub = node.publisher("tracker/m/features", Features, latched=False)
    assert pub.wait_matching(5)
    data = tmp_path / "action" / "001" / "tracker" / "m" / "features" / "data.log"
    for i in range(20):
        pub.put(Features(object="m", names=["a", "b"], values=np.array([i, i * 0.1]), stamp=10.0 + i))
        assert wait_until(lambda: len(_lines(data)) == i + 1, 3), f"sample {i} not on disk before the next"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=5)
    demo = cgda_read(data)
    assert demo.values.shape == (20, 2) and demo.t[-1] == 29.0
    assert data.read_text().endswith("\n")


def test_bad_samples_are_dropped_and_counted_and_recording_goes_on(bus, tmp_path: Path) -> None:
    bus.spawn("-m", "modules.recorder", "--key", "tracker/**", "--dir", str(tmp_path), name="recorder")
    node = bus.node()
    rpc = node.client("recorder/rpc")
    pub = node.publisher("tracker/m/features", Features, latched=False)
    assert pub.wait_matching(5)
    with pytest.raises(Exception, match="not recording"):
        rpc.call("stop")
    rpc.call("start")
    pub.put(Features(object="m", names=["a"], values=np.array([1.0]), stamp=1.0))
    pub.put(Features(object="m", names=["a", "b"], values=np.array([1.0]), stamp=2.0))       # 1 value, 2 names
    pub.put(Features(object="m", names=["a"], values=np.array([np.nan]), stamp=3.0))         # NaN, valid
    node.session.put("tracker/m/features", b"\xc1", encoding="application/msgpack;cgda.Features/1")
    node.session.put("tracker/x/debug", b"", encoding="application/msgpack;cgda.Image/1")         # not recordable
    pub.put(Features(object="m", names=["a"], values=np.array([2.0]), stamp=4.0))
    assert wait_until(lambda: rpc.call("status")["rejected"] == 4, 5)
    assert wait_until(lambda: rpc.call("status")["samples"] == {"tracker/m/features": 2}, 5)
    folder = rpc.call("next")
    assert folder.endswith("002")
    assert rpc.call("stop")["samples"] == {}
    assert not Path(folder).exists()                  # an empty demonstration leaves nothing behind


def test_player_reads_cut_logs_and_refuses_broken_ones(tmp_path: Path) -> None:
    stream = tmp_path / "demo" / "s"
    stream.mkdir(parents=True)
    (stream / "data.log").write_text("0 1.0 5\n1 1.5 6\n2 2.0 7\n3 2.")       # a crash cut the last line
    with pytest.warns(DataWarning, match=r"data.log:4: last line is cut short"):
        (s,) = read_demonstration(tmp_path / "demo")
    assert s.key == "s" and s.values[:, 0].tolist() == [5, 6, 7]
    assert s.message(0).names == ["col0"] and s.message(2).stamp == 2.0
    schedule = Schedule([s], speed=2.0)
    assert schedule.due(0.0) == [(0, 0)] and schedule.due(0.3) == [(0, 1)] and schedule.due(9) == [(0, 2)]
    assert schedule.finished
    arm = tmp_path / "demo" / "arm"                     # one sample is enough to replay; info.log names it
    arm.mkdir()
    (arm / "data.log").write_text("7 3.0 10 -20\n")
    (arm / "info.log").write_text("Type: Bottle;\n[1.0] teo/leftArm/state [connected]\nkey: teo/leftArm/state\n"
                                  "schema: cgda.JointState/1\nobject: \nnames: j0 j1\nunits: deg deg\n")
    with pytest.warns(DataWarning):
        streams = read_demonstration(tmp_path / "demo")
    joint = streams[0].message(0)
    assert [s.key for s in streams] == ["teo/leftArm/state", "s"] and streams[0].object == "arm"
    assert isinstance(joint, JointState) and joint.names == ["j0", "j1"] and joint.stamp == 3.0
    assert joint.position.tolist() == [10, -20]
    (stream / "data.log").write_text("0 1.0 5\n1 1.5 x\n")
    with pytest.raises(DataError, match=r"data.log:2: 'x' is not a number"):
        read_demonstration(tmp_path / "demo")
    with pytest.raises(DataError, match="give the demonstration number"):
        read_demonstration(tmp_path / "nothing-here")


def test_only_a_demonstration_that_ended_is_complete_and_cgda_skips_the_others_by_name(bus, tmp_path: Path) -> None:
    """Three demonstrations stopped over RPC, a fourth cut by SIGKILL, a fifth (a later run, --append)
    cut by Ctrl-C: files whole in all five, only the first three complete; `cgda select` and `learn`
    skip the others naming them unless --include-incomplete. A second run without --append refuses."""
    key, action = "tracker/marker/features", tmp_path / "clean"
    node = bus.node()
    pub = node.publisher(key, Features, latched=False, lossless=True)     # what is lost here is the recorder's doing
    shown = [d.select(["X", "Y", "Z"]) for d in actions(seed=0)["CLEAN"][:5]]

    def show(rpc, k: int) -> Path:
        """Starts demonstration k and streams it; returns its data.log once every sample is on disk."""
        folder = Path(rpc.call("start"))
        assert folder == action / f"{k + 1:03d}"
        d = shown[k]
        for i in range(0, len(d.t), 4):
            pub.put(Features(object="marker", names=list(d.feature_names), values=d.values[i],
                             units=["mm"] * 3, stamp=100.0 * k + d.t[i]))
        data = folder / "tracker" / "marker" / "features" / "data.log"
        assert wait_until(lambda: len(_lines(data)) == len(range(0, len(d.t), 4)), 10), (k, len(_lines(data)))
        return data

    first = bus.spawn("-m", "modules.recorder", "--key", key, "--dir", str(tmp_path), "--action", "clean",
                      name="recorder")
    rpc = node.client("recorder/rpc")
    assert pub.wait_matching(5)
    files = []
    for k in range(3):
        files.append(show(rpc, k))
        rpc.call("stop")
    files.append(show(rpc, 3))
    os.kill(first.pid, signal.SIGKILL)
    first.wait(timeout=5)

    refused = bus.spawn("-m", "modules.recorder", "--key", key, "--dir", str(tmp_path), "--name", "again")
    assert refused.wait(timeout=30) == 1
    assert f"{tmp_path} holds 4 demonstration(s) of an earlier run (clean/001, clean/002, clean/003, …)" \
        in bus.output(refused, 5)
    assert not (action / "005").exists()
    appended = bus.spawn("-m", "modules.recorder", "--key", key, "--dir", str(tmp_path), "--action", "clean",
                         "--append", "--name", "again", name="again")
    files.append(show(node.client("again/rpc"), 4))
    appended.send_signal(signal.SIGINT)                        # Ctrl-C mid-demonstration
    assert appended.wait(timeout=10) == 0

    assert [recording_state(f) for f in files] == [Recording.COMPLETE] * 3 + [Recording.OPEN, Recording.INTERRUPTED]
    assert all(cgda_read(f).values.shape == (len(range(0, len(d.t), 4)), 3) for f, d in zip(files, shown))
    with pytest.warns(DataWarning, match=r"incomplete recording \(open"):
        read_demonstration(action / "004")                     # the player replays it, saying so
    select = CliRunner().invoke(app, ["select", str(action), "--json"])
    assert select.exit_code == 0, select.output
    assert [d["source"] for d in json.loads(select.stdout)["demonstrations"]] == list(map(str, files[:3]))
    for f, why in ((files[3], "never closed by the recorder"),
                   (files[4], "the recorder was stopped before its demonstration ended")):
        assert f"warning: {f}: incomplete recording ({why}" in select.stderr
        assert "skipped (--include-incomplete keeps it)" in select.stderr
    kept = CliRunner().invoke(app, ["select", str(action), "--include-incomplete", "--json"])
    assert kept.exit_code == 0, kept.output
    assert len(json.loads(kept.stdout)["demonstrations"]) == 5 and "kept (--include-incomplete)" in kept.stderr
    for flags, count in (([], 3), (["--include-incomplete"], 5)):
        learn = CliRunner().invoke(app, ["learn", *map(str, files), "--name", "clean", "--library",
                                         str(tmp_path / "lib"), "--json", *flags])
        assert learn.exit_code == 0, learn.output
        provenance = json.loads(learn.stdout)["provenance"]
        assert len(provenance["demonstrations"]) + len(provenance["discarded_demonstrations"]) == count
        assert f"warning: {files[3]}: incomplete recording" in learn.stderr
