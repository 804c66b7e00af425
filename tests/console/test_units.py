"""The console's pieces without a bus: target keys, command splitting, completion, reply and
sample formatting, message building from the command line, rate statistics."""
from __future__ import annotations

import json

import msgspec
import numpy as np
import pytest

from modules.console.echo import decode_sample, format_json, format_text
from modules.console.hz import RateMeter, format_stats
from modules.console.pub import FieldError, build_message, find_schema
from modules.console.repl import VocabularyCompleter, format_help, format_reply, rpc_key, split_commands
from shared.bus import Header, InvalidKey, messages as m
from shared.contracts.board import JointCommand, JointState
from shared.contracts.camera import Image
from shared.contracts.tracker import Features
from shared.bus.codec import DecodeError, encode, encoding_of

pytestmark = pytest.mark.timeout(20)

ROWS = [["get enc j", "one encoder"], ["get encs", "all encoders"], ["get llim j", "limits"],
        ["help", "this list"], ["set icmd cmod j pos|vel|posd", "control mode"],
        ["set pos j v", "move a joint"], ["set poss (…)", "move all"], ["stat", ""]]


@pytest.mark.parametrize("target, key", [
    ("teoSim/leftArm", "teoSim/leftArm/rpc"),
    ("teoSim/leftArm/CartesianControl", "teoSim/leftArm/CartesianControl/rpc"),
    ("dart_sim", "dart_sim/rpc"),
    ("/teo/leftArm/", "teo/leftArm/rpc"),
    ("teo/leftArm/rpc", "teo/leftArm/rpc"),
])
def test_target_names_its_rpc_key(target: str, key: str) -> None:
    assert rpc_key(target) == key


def test_bad_target_is_refused_with_its_name() -> None:
    with pytest.raises(InvalidKey, match="console target 'teo//leftArm/rpc'"):
        rpc_key("teo//leftArm")


def test_commands_split_on_semicolons_outside_quotes() -> None:
    assert split_commands("set pos 0 10; get encs;; ") == ["set pos 0 10", "get encs"]
    assert split_commands('say "a; b" ; get encs') == ['say "a; b"', "get encs"]


@pytest.mark.parametrize("typed, current, expected", [
    ([], "", {"get", "help", "set", "stat"}),
    ([], "s", {"set", "stat"}),
    (["get"], "en", {"enc", "encs"}),
    (["get"], "l", {"llim"}),
    (["set"], "", {"icmd", "pos", "poss"}),
    (["set", "icmd"], "", {"cmod"}),
    (["set", "icmd", "cmod", "2"], "po", {"pos", "posd"}),
    (["set", "pos"], "", set()),          # arguments are never completed as words
    (["get", "encs"], "", set()),
    (["nonsense"], "", set()),
])
def test_completion_offers_next_command_word(typed: list[str], current: str, expected: set[str]) -> None:
    assert set(VocabularyCompleter(ROWS).candidates(typed, current)) == expected


def test_completion_describes_a_finished_command() -> None:
    found = VocabularyCompleter(ROWS).candidates(["get"], "encs")
    assert found == {"encs": "get encs — all encoders"}


def test_replies_print_the_yarp_way() -> None:
    assert format_reply(m.RpcReply(ok=True, value=[0.0, 15.5, -3])) == "[ok] (0 15.5 -3)"
    assert format_reply(m.RpcReply(ok=True)) == "[ok]"
    assert format_reply(m.RpcReply(ok=False, error="joint 7?")) == "[fail] joint 7?"
    lines = format_help([["get encs", "all encoders"], ["set pos j v", "move"]]).splitlines()
    assert lines == ["  get encs     all encoders", "  set pos j v  move"]


def test_echo_shows_a_registered_schema_compactly() -> None:
    state = JointState(names=["a", "b"], position=np.array([1.5, -2.0]), mode=["pos", "vel"])
    header = Header(seq=7, t_ns=1_700_000_000_000_000_000, source="sim")
    d = decode_sample("teo/arm/state", encoding_of(JointState), encode(state), header.pack())
    assert isinstance(d.value, JointState) and d.schema == "cgda.JointState/1"
    text = format_text(d)
    assert text.splitlines()[0].startswith("--- teo/arm/state  cgda.JointState/1  #7 from sim at ")
    assert "position: [ 1.5 -2. ]  float64[2]" in text and "mode: [pos, vel]" in text
    record = json.loads(format_json(d))
    assert record["value"]["position"] == [1.5, -2.0] and record["seq"] == 7 and record["source"] == "sim"


def test_echo_summarises_big_arrays() -> None:
    image = Image(width=4, height=2, encoding="rgb8", data=np.arange(24, dtype=np.uint8).reshape(2, 4, 3))
    text = format_text(decode_sample("cam/rgb", encoding_of(Image), encode(image)))
    assert "data: uint8[2, 4, 3] min 0 max 23 mean 11.5" in text
    long = Features(object="o", names=[f"f{i}" for i in range(40)], values=np.arange(40.0))
    text = format_text(decode_sample("t/f", encoding_of(Features), encode(long)))
    assert "..." in text.split("values: ")[1].splitlines()[0] and "(40 items)" in text


def test_echo_decodes_unknown_msgpack_and_other_encodings() -> None:
    payload = msgspec.msgpack.encode({"n": 3, "v": {"dtype": "<f4", "shape": [2], "data": b"\0\0\x80?\0\0\0@"}})
    d = decode_sample("x/y", "application/msgpack;other.Thing/3", payload)
    assert d.schema == "other.Thing/3" and d.value["v"].tolist() == [1.0, 2.0]
    assert decode_sample("x/t", "text/plain", b"hello").value == "hello"
    assert "<3 bytes: 01 02 03>" in format_text(decode_sample("x/b", "zenoh/bytes", b"\1\2\3"))


def test_echo_names_the_key_of_a_sample_that_does_not_decode() -> None:
    truncated = encode(JointCommand(mode="pos", values=np.zeros(6)))[:-5]
    with pytest.raises(DecodeError, match="teo/arm/command"):
        decode_sample("teo/arm/command", encoding_of(JointCommand), truncated)
    with pytest.raises(DecodeError, match="x/y"):
        decode_sample("x/y", "application/msgpack", b"\xc1")


def test_pub_builds_a_checked_message() -> None:
    msg = build_message("cgda.JointCommand", ["mode=posd", "values=(10 20 0 0 0 -5.5)", "joints=(0 1 2 3 4 5)"])
    assert isinstance(msg, JointCommand) and msg.mode == "posd" and msg.joints == [0, 1, 2, 3, 4, 5]
    assert msg.values.dtype == np.float64 and msg.values.tolist() == [10, 20, 0, 0, 0, -5.5]
    ev = build_message("cgda.Event/1", ["kind=note", "source=me", "text=two words"])
    assert ev.text == "two words"
    feats = build_message("cgda.Features", ["object=ball", "names=(x)", "values=3", "valid=false"])
    assert feats.values.tolist() == [3.0] and feats.valid is False and feats.names == ["x"]
    assert find_schema("cgda.JointState") is JointState


@pytest.mark.parametrize("fields, error", [
    (["mode=pos"], r"cgda.JointCommand/1: Object missing required field `values`"),
    (["mode=pos", "vals=(1 2)"], r"no field 'vals'; fields: mode, values, joints, stamp"),
    (["mode=pos", "values=(1 nan)"], r"field 'values': non-finite number"),
    (["mode=pos", "values=(1 2"], r"field 'values': unbalanced '\('"),
    (["mode=pos", "values=(1 2)", "joints=(0.5 1)"], r"Expected `int`, got `float` - at `\$.joints\[0\]`"),
    (["mode=pos", "values=(1 two)"], r"at `\$.values`"),
    (["mode", "values=1"], r"'mode' is not FIELD=VALUE"),
    (["mode=a", "mode=b", "values=1"], r"field 'mode' given twice"),
])
def test_pub_refuses_bad_fields_naming_them(fields: list[str], error: str) -> None:
    with pytest.raises(FieldError, match=error):
        build_message("cgda.JointCommand", fields)


def test_pub_refuses_an_unknown_schema_listing_the_known_ones() -> None:
    with pytest.raises(FieldError, match=r"unknown schema 'cgda.Nope'; known: .*cgda.JointCommand/1"):
        build_message("cgda.Nope", [])


def test_rate_meter_reports_over_its_window() -> None:
    meter = RateMeter(window=1.05)
    assert meter.stats(0.0) is None
    for i in range(30):                       # 0.0 … 2.9 s at 10 Hz
        meter.add(i * 0.1)
    stats = meter.stats(2.9)
    assert stats is not None and stats.rate == pytest.approx(10.0) and stats.samples == 11
    assert stats.min == pytest.approx(0.1) and stats.max == pytest.approx(0.1) and stats.std < 1e-9
    assert meter.stats(10.0) is None          # nothing arrived in the last window
    assert format_stats(stats).startswith("average rate: 10.000\n\tmin: 0.100s max: 0.100s")
    with pytest.raises(ValueError, match="window"):
        RateMeter(0)
