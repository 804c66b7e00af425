"""`cgda pub KEY SCHEMA FIELD=VALUE…`: builds a message of a registered schema from the command
line, checks it as every receiver would, and publishes it once or at a rate.

Values are YARP words (shared.bus.parse_words): `values="(10 20 0 0 0 0)"` is a list, `true`,
`false` and `null` are literals, and a text field takes its text verbatim. Array fields become
float64 arrays. Non-finite numbers are refused: this tool is how people drive arms by hand.
"""
from __future__ import annotations

import math
import sys
import time
from typing import Any, TextIO

import msgspec
import numpy as np

from modules.console.echo import render_fields
from shared.bus import Node, WordsError, codec, parse_words
from shared.contracts import schemas

_LITERALS: dict[str, Any] = {"true": True, "false": False, "null": None}


class FieldError(ValueError):
    """A command-line field that does not fit the schema; the text names schema and field."""


def find_schema(name: str) -> type[msgspec.Struct]:
    """`cgda.JointCommand/1`, or `cgda.JointCommand` for its newest version."""
    known = schemas()
    if name in known:
        return known[name]
    versions = sorted(((int(s.rpartition("/")[2]), cls) for s, cls in known.items()
                       if s.rpartition("/")[0] == name), key=lambda v: v[0])
    if not versions:
        raise FieldError(f"unknown schema {name!r}; known: {', '.join(sorted(known))}")
    return versions[-1][1]


def _literal(value: Any) -> Any:
    if isinstance(value, list):
        return [_literal(v) for v in value]
    return _LITERALS.get(value, value) if isinstance(value, str) else value


def _finite(value: Any) -> bool:
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return not isinstance(value, float) or math.isfinite(value)


def _array_hook(typ: type, obj: Any) -> Any:
    if typ is np.ndarray:
        return np.atleast_1d(np.asarray(obj, dtype=np.float64))
    raise NotImplementedError(f"cannot build a {typ.__name__} from the command line")


def parse_fields(cls: type[msgspec.Struct], fields: list[str]) -> dict[str, Any]:
    """`["mode=posd", "values=(10 20)"]` → {"mode": "posd", "values": [10, 20]}, checked field by field."""
    schema = codec.schema_of(cls)
    types = {f.name: f.type for f in msgspec.inspect.type_info(cls).fields}
    values: dict[str, Any] = {}
    for item in fields:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise FieldError(f"{schema}: {item!r} is not FIELD=VALUE")
        if name not in types:
            raise FieldError(f"{schema}: no field {name!r}; fields: {', '.join(types)}")
        if name in values:
            raise FieldError(f"{schema}: field {name!r} given twice")
        if isinstance(types[name], msgspec.inspect.StrType):
            values[name] = text
            continue
        try:
            words = _literal(parse_words(text))
        except WordsError as exc:
            raise FieldError(f"{schema}: field {name!r}: {exc}") from None
        value = words[0] if len(words) == 1 else words
        if not _finite(value):
            raise FieldError(f"{schema}: field {name!r}: non-finite number in {text!r}")
        values[name] = value
    return values


def build_message(schema: str, fields: list[str]) -> msgspec.Struct:
    """The message, validated as a receiver would validate it; FieldError says what is wrong where."""
    cls = find_schema(schema)
    try:
        return msgspec.convert(parse_fields(cls, fields), cls, dec_hook=_array_hook)
    except msgspec.ValidationError as exc:
        raise FieldError(f"{codec.schema_of(cls)}: {exc}") from None


def publish(node: Node, key: str, msg: msgspec.Struct, rate: float, once: bool, wait: float,
            stamp: bool, out: TextIO = sys.stdout, err: TextIO = sys.stderr) -> int:
    """Publishes `msg` once, or every 1/`rate` s until Ctrl-C; returns how many were sent.
    `stamp` refreshes the message's `stamp` field to the send time, as a live source would."""
    pub = node.publisher(key, type(msg), latched=False)
    if not pub.wait_matching(wait):
        print(f"cgda pub: nobody subscribes to {key} yet (waited {wait:g} s); publishing anyway",
              file=err, flush=True)
    print(f"publishing {codec.schema_of(type(msg))} on {key}" + ("" if once else f" at {rate:g} Hz"),
          file=out, flush=True)
    print("\n".join(render_fields(msg, "  ")), file=out, flush=True)
    sent, next_t = 0, time.monotonic()
    while True:
        pub.put(msgspec.structs.replace(msg, stamp=time.time()) if stamp else msg)
        sent += 1
        if once:
            return sent
        next_t += 1.0 / rate
        time.sleep(max(0.0, next_t - time.monotonic()))
