"""RPC limits between real processes: oversized, malformed and stale requests are refused before
they run, and a long command does not hold up the others on its key (shared/bus, every module)."""
from __future__ import annotations

import time
from typing import Iterator

import msgspec
import pytest
import zenoh

from shared.bus import Node, RpcError, messages as m
from shared.bus.codec import decode, encode, encoding_of
from shared.bus.messages import RpcReply, RpcRequest
from tests.support import Bus

pytestmark = pytest.mark.timeout(90)

TEXT = zenoh.Encoding("text/plain")
WORDS = zenoh.Encoding(encoding_of(RpcRequest))


@pytest.fixture(scope="module")
def relay() -> Iterator[Bus]:
    """One relay module for every check here: one process start instead of one per test."""
    bus = Bus()
    try:
        bus.spawn("tests/bus/relay_module.py", "--prefix", "t", name="relay")
        yield bus
    finally:
        bus.close()


@pytest.fixture(scope="module")
def node(relay: Bus) -> Node:
    """A session that has seen the relay's keys: a fresh one sends its first query into the void."""
    n = relay.node()
    assert n.client("relay/rpc", timeout=5).call("status")["name"] == "relay"
    assert n.request("t/relay/echo", m.Event(kind="x", source="test"), m.Event, timeout=5).kind == "x"
    return n


def ask_raw(session: zenoh.Session, payload: bytes | str, encoding: zenoh.Encoding,
            timeout: float = 10.0) -> RpcReply:
    """One query to the relay's words as any Zenoh client would send it; its decoded reply."""
    replies = list(session.get("relay/rpc", payload=payload, encoding=encoding, timeout=timeout))
    assert len(replies) == 1 and replies[0].ok is not None, replies
    return decode(replies[0].ok.payload.to_bytes(), RpcReply)


def test_a_1_mb_request_is_refused_at_once_and_the_key_keeps_serving(node: Node) -> None:
    client = node.client("relay/rpc", timeout=5)
    assert client.call("status")["name"] == "relay"
    huge_text = "get errors " + "1 " * 500_000                       # 1 MB of words, as `yarp rpc` sends
    huge_words = encode(RpcRequest(["get", "errors", "x" * 1_000_000]))
    t0 = time.monotonic()
    for _ in range(5):                       # back to back: each was 4 s of parsing on this key before
        text = ask_raw(node.session, huge_text, TEXT)
        packed = ask_raw(node.session, huge_words, WORDS)
    refusing = time.monotonic() - t0
    assert not text.ok and "get errors: a request of 1000011 bytes exceeds the 65536-byte limit" in text.error
    assert not packed.ok and "exceeds the 65536-byte limit" in packed.error
    assert len(text.error) < 200                                   # named, not echoed back
    assert refusing < 5.0, f"10 refusals took {refusing:.1f} s"    # generous: about 10 ms each when idle
    assert client.call("get", "errors") == {name: 0 for name in client.call("get", "errors")}
    assert client.call("status")["rpc_refused"]["relay/rpc"] >= 10


@pytest.mark.parametrize("payload, encoding, reason", [
    ("set pos 0 (((", TEXT, "unbalanced '('"),
    ('get "errors', TEXT, "No closing quotation"),
    ("get errors " + "1 " * 5000, TEXT, "more than 4096 words"),
    ("get errors " + "(" * 40 + ")" * 40, TEXT, "nested deeper than 32"),
    (b"\xc1garbage", WORDS, "cgda.RpcRequest/1"),
    (msgspec.msgpack.encode({"verbs": ["help"]}), WORDS, "missing required field `words`"),
    (msgspec.msgpack.encode({"words": ["get", "errors", list(range(5000))]}), WORDS, "exceeds the limits"),
    (b"\x81\xa5words" + b"\x91" * 60_000 + b"\xc0", WORDS, "nested too deep to decode"),
    (encode(RpcRequest(["help"])), zenoh.Encoding(encoding_of(m.Event)),
     "where 'application/msgpack;cgda.RpcRequest/1'"),
], ids=["unbalanced", "open-quote", "too-many-words", "too-deep", "not-msgpack", "wrong-fields",
        "too-many-packed-words", "too-deep-to-decode", "wrong-schema"])
def test_a_malformed_request_is_a_plain_failure_naming_what_is_wrong(
        node: Node, payload: bytes | str, encoding: zenoh.Encoding, reason: str) -> None:
    reply = ask_raw(node.session, payload, encoding)
    assert not reply.ok and reason in reply.error and "internal error" not in reply.error, reply.error


def test_the_relay_logged_no_traceback_for_bad_requests(relay: Bus) -> None:
    """Runs after the checks above (file order): refusals are warnings, never `internal error`."""
    out = relay.output(relay._procs[0])
    assert "refused a request" in out and "Traceback" not in out and "internal error" not in out, out


def test_a_request_past_its_deadline_is_answered_unrun(node: Node) -> None:
    """Three ordinary (2 s) commands queued behind each other: the third waited 3 s, so its client
    has given up and it is not run; the same for typed requests served with a 2 s timeout."""
    words = [node.session.get("relay/rpc", payload=text, encoding=TEXT, timeout=10)
             for text in ("nap 1.5", "nap 1.5", "nap 0")]
    slow = encode(m.Event(kind="sleep", source="test", stamp=1.5))
    typed = [node.session.get("t/relay/echo", payload=p, encoding=encoding_of(m.Event), timeout=10)
             for p in (slow, slow, encode(m.Event(kind="sleep", source="test")))]
    first, *_, last = [decode(list(r)[0].ok.payload.to_bytes(), RpcReply) for r in words]
    assert first.ok
    assert not last.ok and "nap S: not run, it waited" in last.error and "beyond its 2 s deadline" in last.error
    typed_replies = [list(r)[0] for r in typed]
    assert typed_replies[0].ok is not None
    assert typed_replies[2].err is not None and "beyond its 2 s deadline" in typed_replies[2].err.payload.to_string()
    naps = node.client("relay/rpc").call("get", "naps")
    assert naps <= 2                                              # the stale one did not sleep


def test_a_typed_request_above_its_schema_limit_is_refused_before_decoding(node: Node) -> None:
    with pytest.raises(RpcError, match="exceeds its 65536-byte limit"):
        node.request("t/relay/echo", m.Event(kind="x", source="test", text="x" * 100_000), m.Event, timeout=5)
    assert node.request("t/relay/echo", m.Event(kind="x", source="test"), m.Event, timeout=5).kind == "x"


def test_stop_is_answered_while_a_long_command_runs_on_the_same_key(node: Node) -> None:
    client = node.client("relay/rpc", timeout=2)
    waiting = node.session.get("relay/rpc", payload="wait 25", encoding=TEXT, timeout=30)
    t0 = time.monotonic()
    done: list[RpcReply] = []
    while not done and time.monotonic() - t0 < 20:
        t_stop = time.monotonic()
        assert client.call("stop") is None                # answered while `wait` runs
        assert time.monotonic() - t_stop < 1.5
        if (reply := waiting.try_recv()) is not None:
            done.append(decode(reply.ok.payload.to_bytes(), RpcReply))
        time.sleep(0.05)
    assert done and done[0].value == "stopped", done
