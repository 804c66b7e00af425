"""`cgda echo KEY`: prints the samples on a key, decoded by the schema their encoding names.

A schema on the wire (shared.contracts.schemas()) is decoded and validated as its Struct; other
msgpack is shown as plain values (array maps rebuilt), text as text, anything else as bytes.
A sample that does not decode is reported on stderr and the echo goes on.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from datetime import datetime
from typing import Any, TextIO

import msgspec
import numpy as np
import zenoh
import zenoh.ext as zext

from shared.bus import codec
from shared.bus.codec import MSGPACK, DecodeError, Header
from shared.contracts import schemas

_ARRAY_KEYS = {"dtype", "shape", "data"}
_TEXT = ("text/", "zenoh/string")
MAX_INLINE = 16
"""Longest array or list shown in full; longer ones show their ends."""


@dataclass(frozen=True)
class Decoded:
    key: str
    schema: str
    value: Any       # a registered Struct, plain msgpack values with arrays rebuilt, str, or bytes
    header: Header | None


def _rebuild_arrays(value: Any) -> Any:
    if isinstance(value, dict):
        if set(value) == _ARRAY_KEYS:
            return codec.array_from_wire(value)
        return {k: _rebuild_arrays(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rebuild_arrays(v) for v in value]
    return value


def decode_sample(key: str, encoding: str, payload: bytes, attachment: bytes | None = None) -> Decoded:
    """Decodes one sample; raises DecodeError naming the key when the payload does not match its encoding."""
    header = Header.unpack(attachment)
    if encoding.startswith(MSGPACK):
        schema = encoding.partition(";")[2]
        cls = schemas().get(schema)
        if cls is not None:
            return Decoded(key, schema, codec.decode(payload, cls, encoding, where=key), header)
        try:
            value = _rebuild_arrays(msgspec.msgpack.decode(payload))
        except (msgspec.DecodeError, DecodeError) as exc:
            raise DecodeError(f"{key}: {encoding}: {exc}") from None
        return Decoded(key, schema or MSGPACK, value, header)
    if encoding.startswith(_TEXT):
        return Decoded(key, encoding, payload.decode("utf-8", "replace"), header)
    return Decoded(key, encoding, payload, header)


def _fields(value: Any) -> Any:
    return {f: getattr(value, f) for f in value.__struct_fields__} if isinstance(value, msgspec.Struct) else value


def _array(a: np.ndarray) -> str:
    kind = f"{a.dtype}{list(a.shape)}"
    if a.ndim > 1:
        if a.size == 0 or a.dtype.kind == "b":
            return kind
        return f"{kind} min {a.min():.6g} max {a.max():.6g} mean {a.mean():.6g}"
    text = np.array2string(a, precision=4, separator=" ", threshold=MAX_INLINE, edgeitems=4,
                           max_line_width=10**9)
    return f"{text}  {kind}"


def _inline(value: Any) -> str:
    value = _fields(value)
    if isinstance(value, np.ndarray):
        return _array(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_inline(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        shown = value if len(value) <= MAX_INLINE else value[:4] + ["…"] + value[-4:]
        more = f"  ({len(value)} items)" if len(value) > MAX_INLINE else ""
        return "[" + ", ".join(_inline(v) for v in shown) + "]" + more
    if isinstance(value, (bytes, bytearray, memoryview)):
        data = bytes(value)
        return f"<{len(data)} bytes: {data[:16].hex(' ')}{' …' if len(data) > 16 else ''}>"
    if isinstance(value, float):
        return f"{value:.6g}"
    if value is None:
        return "null"
    if isinstance(value, str) and not value:
        return "''"
    return str(value)


def render_fields(value: Any, indent: str = "") -> list[str]:
    """YAML-like lines: one per field, nested maps indented, arrays and lists on one line."""
    value = _fields(value)
    if not isinstance(value, dict):
        return [indent + _inline(value)]
    lines = []
    for k, v in value.items():
        v = _fields(v)
        if isinstance(v, dict) and v:
            lines += [f"{indent}{k}:", *render_fields(v, indent + "  ")]
        else:
            lines.append(f"{indent}{k}: {_inline(v)}")
    return lines


def format_text(d: Decoded) -> str:
    head = f"--- {d.key}  {d.schema}"
    if d.header:
        at = datetime.fromtimestamp(d.header.t_ns / 1e9).strftime("%H:%M:%S.%f")[:-3]
        head += f"  #{d.header.seq} from {d.header.source} at {at}"
    return "\n".join([head, *render_fields(d.value)])


def _json_hook(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot show a {type(obj).__name__} as JSON")


def format_json(d: Decoded) -> str:
    """One JSON object per sample (arrays in full, bytes base64), for `jq` and scripts."""
    h = d.header
    record = {"key": d.key, "schema": d.schema, "seq": h.seq if h else None, "t_ns": h.t_ns if h else None,
              "source": h.source if h else None, "value": d.value}
    return msgspec.json.encode(record, enc_hook=_json_hook).decode()


def echo(session: zenoh.Session, key: str, count: int | None, as_json: bool,
         out: TextIO = sys.stdout, err: TextIO = sys.stderr) -> None:
    """Prints samples on `key` until `count` have been shown (or Ctrl-C); the latest latched
    sample of each publisher comes first, as `rostopic echo` shows a latched topic."""
    sub = zext.declare_advanced_subscriber(
        session, key, zenoh.handlers.RingChannel(256),
        history=zext.HistoryConfig(detect_late_publishers=True, max_samples=1))
    shown = 0
    while count is None or shown < count:
        sample = sub.recv()
        try:
            decoded = decode_sample(str(sample.key_expr), str(sample.encoding), sample.payload.to_bytes(),
                                    sample.attachment.to_bytes() if sample.attachment else None)
            text = format_json(decoded) if as_json else format_text(decoded)
        except (DecodeError, TypeError) as exc:
            print(f"cgda echo: bad sample: {exc}", file=err, flush=True)
            continue
        print(text, file=out, flush=True)
        shown += 1
