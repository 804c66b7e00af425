"""The live fuzzer (tests/fuzz/live.py) against the simulated TEO app: every key its modules listen
to, 500 samples each, with 0 crashes, 0 hangs, 0 positions beyond limits and 0 non-finite values
reaching the simulator. A failure's table names the key, the check and the sample (reproducible
from the seed: `benchmarks/fuzz_stress.py --replay KEY:INDEX`)."""
from __future__ import annotations

import random
import time
from typing import Iterator

import numpy as np
import pytest

from shared.bus import Node, RpcError, Vocabulary
from shared.bus.rpc import MAX_REQUEST_BYTES
from shared.bus.codec import DecodeError, decode
from shared.bus.messages import RpcRequest
from shared.bus.words import parse_words
from shared.contracts.board import JointCommand, JointState, Mode
from shared.robot import load_robot
from tests.fuzz.live import App, Fuzzer, Watch, Words, word_sample
from tests.support import ROOT, Bus, wait_until

pytestmark = pytest.mark.timeout(300)
SAMPLES = 500
SEED = 14


@pytest.fixture(scope="module")
def fuzzer(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Fuzzer]:
    with App(ROOT / "apps" / "teo_sim.yaml", tmp_path_factory.mktemp("teo_sim") / "run") as app:
        f = Fuzzer(app, seed=SEED)
        try:
            yield f
        finally:
            f.close()


def test_every_key_of_the_sim_app_survives_its_fuzzing(fuzzer: Fuzzer) -> None:
    report = fuzzer.run(SAMPLES)
    fuzzed = {r.target.key: r.samples for r in report.rows}
    for part in ("leftArm", "rightArm"):     # the simulator's wildcard setpoint key, expanded to each part
        for key in (f"teoSim/hw/{part}/setpoint", f"teoSim/{part}/command", f"teoSim/{part}/rpc",
                    f"teoSim/{part}/CartesianControl/rpc", f"teoSim/{part}/trajectory"):
            assert fuzzed.get(key) == SAMPLES, f"{key} got {fuzzed.get(key)} samples:\n{report.table()}"
    assert report.failures == 0, report.table()


def test_the_watch_flags_what_a_module_publishes_wrong_and_ignores_the_fuzzers_own(bus: Bus) -> None:
    """The checks can fail: a module's NaN state and out-of-limit setpoint are caught, the same
    samples from an unlisted sender (the fuzzer's own) are not."""
    arm = load_robot("teo").part("leftArm")
    watcher, board, other = bus.node("watcher"), Node("board", bus.settings()), bus.node("stranger")
    watch = Watch(watcher, "teoSim", {"leftArm": arm}, {"board"})
    try:
        nan_state = JointState(names=list(arm.joint_names), position=np.array([0, np.nan, 0, 0, 0, 0.0]))
        too_far = JointCommand(mode=Mode.POS, values=np.array([arm.joints[0].upper + 30.0]), joints=[0])
        for node in (other, board):
            state = node.publisher("teoSim/hw/leftArm/state", JointState, latched=False)
            setpoint = node.publisher("teoSim/hw/leftArm/setpoint", JointCommand, latched=False)
            assert state.wait_matching(5) and setpoint.wait_matching(5)
            state.put(nan_state)
            setpoint.put(too_far)
        assert wait_until(lambda: len(watch.since(0)) >= 2, 5), watch.since(0)
        time.sleep(0.2)
        texts = [text for _, text in watch.since(0)]
        assert len(texts) == 2 and all("from board" in t for t in texts), texts
        assert any("position[1] = nan" in t for t in texts) and any("pos setpoint of joint 0" in t for t in texts)
    finally:
        watch.close()
        board.close()


def test_no_sample_runs_a_lifecycle_or_long_command() -> None:
    """The fuzzer never ends, resets or stops what it fuzzes, nor blocks a key by design: every sample
    for a vocabulary offering such commands is read and dispatched as a server does, and none runs."""
    ran: list[str] = []
    vocabulary = Vocabulary(status=lambda: {})
    for words, args in (("quit", ""), ("reset", ""), ("stop", ""), ("set stos", ""), ("set stop", "J"),
                        ("restart", "ID"), ("pause", "")):
        vocabulary.add(words, lambda *a, w=words: ran.append(w), args=args)
    vocabulary.add("wait", lambda *a: ran.append("wait"), args="[T]", timeout=600)
    vocabulary.add("set pos", lambda *a: None, help="move J to V (pos|vel)", args="J V")
    words = Words(vocabulary.help())
    assert [c.words for c in words.commands] == [("help",), ("set", "pos"), ("status",)]
    dispatched = 0
    for i in range(3000):
        sample = word_sample(random.Random(f"{SEED}/k/{i}"), "k", i, words, 6, ["leftArm"])
        if len(sample.payload) > MAX_REQUEST_BYTES:     # refused by its size before any parsing
            assert sample.words is not None and not words.excluded(sample.words), sample.describe()
            continue
        try:
            request = parse_words(sample.payload.decode()) if sample.encoding == "text/plain" else \
                decode(sample.payload, RpcRequest).words
            vocabulary.dispatch(request, len(sample.payload))
            dispatched += 1
        except (DecodeError, RpcError, ValueError, TypeError):
            pass
    assert not ran, ran
    assert dispatched > 300      # the samples do reach commands, not only the parser
