"""The bus between real processes: every shared message round-trips, RPC, presence, bad input."""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import msgspec
import numpy as np
import pytest
import zenoh

from shared.bus import NoAnswer, Node, RpcError, Vocabulary, messages as m, parse_words, format_words
from shared.contracts.board import JointCommand, JointState
from shared.contracts.camera import Image
from shared.contracts.tracker import Features
from shared.bus.codec import DecodeError, decode, encode, encoding_of
from tests.support import Bus, wait_until

pytestmark = pytest.mark.timeout(60)

SAMPLES = [
    JointState(names=[f"j{i}" for i in range(6)], position=np.linspace(-90, 90, 6),
                 velocity=np.zeros(6), torque=np.arange(6, dtype=np.float32), mode=["pos"] * 6, stamp=1.5),
    JointCommand(mode="posd", values=np.array([10.0, -5.0]), joints=[0, 3], stamp=2.0),
    Features(object="marker", names=["x", "y", "z"], values=np.array([600.0, -300.0, 100.0]),
               units=["mm"] * 3, valid=False, stamp=3.0),
    Image(width=4, height=3, encoding="rgb8", data=np.arange(36, dtype=np.uint8).reshape(3, 4, 3), stamp=4.0),
    m.Event(kind="restart", source="supervisor", text="sim restarted", data={"count": 2}),
]


def same(a: msgspec.Struct, b: msgspec.Struct) -> bool:
    for field in a.__struct_fields__:
        x, y = getattr(a, field), getattr(b, field)
        if isinstance(x, np.ndarray):
            if x.dtype != y.dtype or not np.array_equal(x, y):
                return False
        elif x != y:
            return False
    return True


@pytest.fixture
def relay(bus: Bus):
    bus.spawn("tests/bus/relay_module.py", "--prefix", "t", name="relay")
    return bus


def test_every_message_type_round_trips_through_another_process(relay: Bus) -> None:
    node = relay.node()
    for sample in SAMPLES:
        name = type(sample).__name__
        sub = node.subscriber(f"t/relay/out/{name}", type(sample), latched=False)
        pub = node.publisher(f"t/relay/in/{name}", type(sample), latched=False)
        assert pub.wait_matching(5), f"relay does not subscribe to {name}"
        got = None
        for _ in range(10):      # until the relay's output publisher has learnt of our subscriber
            pub.put(sample)
            if (got := sub.next(timeout=0.5)) is not None:
                break
        assert got is not None, f"{name} did not come back"
        assert same(sample, got.msg), (sample, got.msg)
        assert got.key == f"t/relay/out/{name}" and got.header.source == "relay"


def test_latched_publisher_serves_late_joiners(bus: Bus) -> None:
    a, b = bus.node(), bus.node()
    pub = a.publisher("t/arm/state", JointState)
    pub.put(SAMPLES[0])
    time.sleep(0.2)
    late = b.subscriber("t/arm/state", JointState)
    assert late.recv(timeout=3) is not None
    assert late.latest() is not None


def test_ring_buffer_keeps_newest(bus: Bus) -> None:
    a, b = bus.node(), bus.node()
    sub = b.subscriber("t/ring", m.Event, depth=4, latched=False)
    arrived: list[str] = []
    b.subscriber("t/ring", m.Event, on_message=lambda e: arrived.append(e.text), latched=False)
    pub = a.publisher("t/ring", m.Event, latched=False)
    assert pub.wait_matching(5)
    for i in range(20):
        pub.put(m.Event(kind="n", source="a", text=str(i)))
    assert wait_until(lambda: len(arrived) == 20, 5)     # same session: the ring has them too
    assert [e.text for e in iter(lambda: sub.recv(timeout=0.1), None)] == ["16", "17", "18", "19"]


def test_rpc_words_errors_and_no_answer(relay: Bus) -> None:
    client = relay.node().client("relay/rpc", timeout=3)
    help_rows = client.call("help")
    assert ["get errors", "rejected samples per input",
            {"access": "read", "timeout": 2.0, "max_bytes": 65536}] in help_rows
    assert {"help", "status", "quit"} <= {row[0] for row in help_rows}
    assert client.call("status")["name"] == "relay"
    reply = client.ask("no", "such", "thing")
    assert not reply.ok and "unknown command" in reply.error
    assert not client.ask("get", "errors", 5).ok      # wrong arity answers usage, not a crash
    with pytest.raises(NoAnswer, match="no module answers on nobody/rpc"):
        relay.node().client("nobody/rpc", timeout=0.3).call("help")


def test_typed_requests_from_threads_keep_several_servers_busy(bus: Bus) -> None:
    for name in ("relayA", "relayB"):
        bus.spawn("tests/bus/relay_module.py", "--prefix", "t", "--name", name, name=name)
    node = bus.node()
    slow = m.Event(kind="sleep", source="test", stamp=0.5)
    keys = ["t/relayA/echo", "t/relayB/echo"]
    for key in keys:                                    # discovery
        assert node.request(key, m.Event(kind="sleep", source="test"), m.Event, timeout=5).kind == "sleep"
    t0 = time.monotonic()
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda key: node.request(key, slow, m.Event, timeout=5), keys))
    assert time.monotonic() - t0 < 0.85          # both servers slept at once: one after the other is 1 s
    assert results == [slow, slow]
    with pytest.raises(RpcError, match="refused: no"):
        node.request("t/relayB/echo", m.Event(kind="fail", source="test", text="no"), m.Event, timeout=5)
    with pytest.raises(NoAnswer, match="no module answers on t/nobody/echo"):
        node.request("t/nobody/echo", slow, m.Event, timeout=0.3)


def test_vocabulary_and_words_in_process(bus: Bus) -> None:
    server, client_node = bus.node(), bus.node()
    voc = Vocabulary(status=lambda: {})
    voc.add("set poss", lambda values: sum(values), args="(V…)")
    voc.add("set pos", lambda j, v: [j, v], args="J V")
    voc.add("boom", lambda: 1 / 0)
    server.serve("t/arm/rpc", voc)
    client = client_node.client("t/arm/rpc")
    assert client.call_text("set poss (1 2 3.5)") == 6.5
    assert client.call("set", "pos", 0, 10.0) == [0, 10.0]
    failed = client.ask("boom")
    assert not failed.ok and "ZeroDivisionError" in failed.error
    assert client.call("set", "pos", 1, 2) == [1, 2]   # still serving after a handler bug
    assert "usage: set pos J V" in client.ask("set", "pos", 1).error
    assert "usage: set pos J V" in client.ask("set", "pos", 1, 2, 3).error
    assert parse_words('set name "a b" (1 (2 x))') == ["set", "name", "a b", [1, [2, "x"]]]
    assert format_words([1, 2.5, "a b"]) == '(1 2.5 "a b")'


def test_vocabulary_checks_the_number_of_words_a_handler_takes() -> None:
    voc = Vocabulary(status=lambda: {})
    voc.add("get", lambda what, part="all": [what, part], args="WHAT [PART]")
    voc.add("log", lambda *words: len(words))
    assert voc.dispatch(["get", "encs"]) == ["encs", "all"]
    assert voc.dispatch(["get", "encs", "arm"]) == ["encs", "arm"]
    assert voc.dispatch(["log"]) == 0 and voc.dispatch(["log", 1, 2, 3]) == 3
    for words in (["get"], ["get", "a", "b", "c"]):
        with pytest.raises(RpcError, match=r"usage: get WHAT \[PART\]"):
            voc.dispatch(words)
    with pytest.raises(ValueError, match="keyword-only 'speed'"):
        voc.add("move", lambda *, speed: speed)


def test_presence_appears_and_vanishes(bus: Bus) -> None:
    watcher = bus.node()
    presence = watcher.watch_presence()
    proc = bus.spawn("tests/bus/relay_module.py", "--name", "vanishing", "--prefix", "t", name="vanishing")
    modules = watcher.live_modules()
    assert "t/relay/in/JointState" in modules["vanishing"]["keys"]["sub"]
    assert modules["vanishing"]["meta"] == 2                     # each key with the schema it carries
    assert modules["vanishing"]["schemas"]["sub"]["t/relay/in/JointState"] == "cgda.JointState/1"
    assert modules["vanishing"]["schemas"]["pub"]["t/relay/out/Image"] == "cgda.Image/1"
    assert modules["vanishing"]["schemas"]["rpc"] == {"vanishing/rpc": "cgda.RpcRequest/1",
                                                      "t/vanishing/echo": "cgda.Event/1"}
    assert modules["vanishing"]["pid"] == proc.pid
    proc.kill()
    assert presence.wait(lambda alive: "vanishing" not in alive, 5)


def test_sigterm_closes_a_module_within_a_second(bus: Bus) -> None:
    proc = bus.spawn("tests/bus/relay_module.py", "--name", "quick", "--prefix", "t", name="quick")
    t0 = time.monotonic()
    proc.terminate()
    assert proc.wait(timeout=5) == 0
    assert time.monotonic() - t0 < 1.0


def test_quit_over_rpc_ends_the_module(bus: Bus) -> None:
    proc = bus.spawn("tests/bus/relay_module.py", "--name", "quitter", "--prefix", "t", name="quitter")
    assert bus.node().client("quitter/rpc").call("quit") == "bye"
    assert proc.wait(timeout=5) == 0


def test_malformed_payloads_are_counted_and_the_module_keeps_running(relay: Bus) -> None:
    key = "t/relay/in/JointState"
    raw = relay.node().session.declare_publisher(key)      # plain Zenoh: anything can be sent
    assert wait_until(lambda: raw.matching_status.matching, 5)
    enc = encoding_of(JointState)
    good = encode(SAMPLES[0])
    bad_array = msgspec.msgpack.encode({"names": ["a"], "position": {"dtype": "<f8", "shape": [10**6],
                                                                     "data": b"\0" * 8}})
    huge = msgspec.msgpack.encode({"names": ["a"], "position": {"dtype": "<f8", "shape": [10**9, 10],
                                                                "data": b""}})
    wrong_type = msgspec.msgpack.encode({"names": "not a list", "position": 3})
    for payload in (good[: len(good) // 2], bad_array, huge, wrong_type, b"\xc1garbage"):
        raw.put(payload, encoding=enc)
    raw.put(good, encoding="application/msgpack;cgda.Event/1")     # wrong schema
    client = relay.node().client("relay/rpc")
    assert wait_until(lambda: client.call("get", "errors")["JointState"] == 6, 5)
    out = relay.node().subscriber("t/relay/out/JointState", JointState, latched=False)
    for _ in range(10):
        raw.put(good, encoding=enc)
        if out.recv(timeout=0.5) is not None:
            break
    else:
        pytest.fail("the relay stopped relaying after bad input")


def test_decode_errors_name_the_key_and_reason() -> None:
    with pytest.raises(DecodeError, match="t/x: schema 'application/msgpack;cgda.Event/1'"):
        decode(encode(SAMPLES[0]), JointState, "application/msgpack;cgda.Event/1", where="t/x")
    with pytest.raises(DecodeError, match="array data has 8 bytes"):
        decode(msgspec.msgpack.encode({"names": [], "position": {"dtype": "<f8", "shape": [2], "data": b"\0" * 8}}),
               JointState, where="t/x")
    with pytest.raises(DecodeError, match="dtype .* not allowed"):
        decode(msgspec.msgpack.encode({"names": [], "position": {"dtype": "|O", "shape": [1], "data": b"\0" * 8}}),
               JointState, where="t/x")


def test_plain_zenoh_and_msgpack_client_interoperates(relay: Bus) -> None:
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "tests/bus/plain_client.py", relay.endpoint, relay.namespace],
                         capture_output=True, timeout=30, cwd=relay.env()["PYTHONPATH"], check=True)
    seen = json.loads(out.stdout)
    assert seen["encoding"] == "application/msgpack;cgda.JointState/1"
    assert seen["names"] == ["a", "b"] and seen["position"] == [1.5, -2.0]
    assert seen["source"] == "relay"
    assert seen["rpc"]["ok"] is True and seen["rpc"]["value"]["JointState"] >= 1
    assert seen["rpc_text"]["ok"] is True and seen["rpc_text"]["value"]["JointState"] == 0


def test_a_command_declares_what_it_is_and_help_shows_it(bus: Bus) -> None:
    """Read-only or commanding, its own timeout, its request limit: declared once, in `help`, enforced."""
    voc = Vocabulary(status=lambda: {"moves": 0})
    voc.add("get pos", lambda: 1.0, read=True)
    voc.add("wait", lambda: "ok", timeout=30.0)
    voc.add("set poss", lambda values: len(values), max_bytes=100)
    rows = {usage: declared for usage, _, declared in voc.help()}
    assert rows["get pos"] == {"access": "read", "timeout": 2.0, "max_bytes": 65536}
    assert rows["wait"] == {"access": "command", "timeout": 30.0, "max_bytes": 65536}
    assert rows["help"]["access"] == rows["status"]["access"] == "read"
    assert voc.dispatch(["status"]) == {"moves": 0}
    server = bus.node()
    server.serve("t/limits/rpc", voc)
    client = bus.node().client("t/limits/rpc")
    assert client.call("set", "poss", [1, 2]) == 2
    refused = client.ask("set", "poss", list(range(100)))
    assert not refused.ok and "exceeds its 100-byte limit" in refused.error
    with pytest.raises(ValueError, match="timeout and max_bytes must be positive"):
        voc.add("bad", lambda: 0, timeout=0)
