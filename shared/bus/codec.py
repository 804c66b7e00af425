"""The wire format: msgpack bodies, a schema in the encoding, a header in the attachment.

- payload: msgpack map of the message's fields; numpy arrays are maps
  `{"dtype": "<f8", "shape": [6], "data": <raw bytes>}` (little-endian numpy dtype strings);
- encoding: `application/msgpack;<schema>/<version>`, e.g. `application/msgpack;cgda.JointState/1`;
- attachment: msgpack array header `[header_version, seq, t_ns, source]`.
Anything a receiver cannot trust raises `DecodeError` naming the key and the reason.
"""
from __future__ import annotations

import enum
import math
import time
import types
import typing
from dataclasses import dataclass
from typing import Any, Callable, TypeVar

import msgspec
import numpy as np

MSGPACK = "application/msgpack"
HEADER_VERSION = 1
MAX_ARRAY_BYTES = 64 * 1024 * 1024
_ALLOWED_KINDS = set("biuf")     # bool, signed, unsigned, float: never object arrays

T = TypeVar("T", bound=msgspec.Struct)
_REGISTRY: dict[str, type[msgspec.Struct]] = {}
_SCHEMA_OF: dict[type, str] = {}
_ENCODING_OF: dict[type, str] = {}


class DecodeError(ValueError):
    """A sample that does not match what its receiver expects (shape, schema, truncation, size)."""


def message(name: str, version: int) -> Callable[[type[T]], type[T]]:
    """Registers a Struct as schema `name/version`, the string carried in the Zenoh encoding."""
    def register(cls: type[T]) -> type[T]:
        schema = f"{name}/{version}"
        if schema in _REGISTRY and _REGISTRY[schema] is not cls:
            raise ValueError(f"schema {schema} registered twice")
        _REGISTRY[schema] = cls
        _SCHEMA_OF[cls] = schema
        _ENCODING_OF[cls] = f"{MSGPACK};{schema}"
        return cls
    return register


def schema_of(cls: type) -> str:
    try:
        return _SCHEMA_OF[cls]
    except KeyError:
        raise TypeError(f"{cls.__name__} is not a registered message (use @message)") from None


def encoding_of(cls: type) -> str:
    try:
        return _ENCODING_OF[cls]
    except KeyError:
        raise TypeError(f"{cls.__name__} is not a registered message (use @message)") from None


def registered() -> dict[str, type[msgspec.Struct]]:
    return dict(_REGISTRY)


def unit(symbol: str, what: str = "") -> msgspec.Meta:
    """A field's unit, for `cgda schema show`: `position: Annotated[np.ndarray, unit("deg")]`."""
    return msgspec.Meta(description=what or None, extra={"unit": symbol})


@dataclass(frozen=True)
class FieldDoc:
    """One field of a schema as `cgda schema show` prints it."""
    name: str
    type: str
    unit: str
    default: str            # "" when the field is required
    what: str


def describe(cls: type[msgspec.Struct]) -> list[FieldDoc]:
    """The fields of a registered message with their types, units and defaults."""
    hints = typing.get_type_hints(cls, include_extras=True)
    docs = []
    for f in msgspec.structs.fields(cls):
        hint, meta = hints[f.name], None
        if typing.get_origin(hint) is typing.Annotated:
            hint, *extras = typing.get_args(hint)
            meta = next((m for m in extras if isinstance(m, msgspec.Meta)), None)
        value = None if f.required else f.default if f.default is not msgspec.NODEFAULT else f.default_factory()
        default = "" if f.required else repr(plain(value))
        docs.append(FieldDoc(f.name, _type_name(hint), (meta.extra or {}).get("unit", "") if meta else "",
                             default, (meta.description or "") if meta else ""))
    return docs


def _type_name(hint: Any) -> str:
    if hint is np.ndarray:
        return "array"
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return "|".join(str(m.value) for m in hint)
    if isinstance(hint, type):
        return hint.__name__
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return " | ".join("nil" if a is type(None) else _type_name(a) for a in args)
    name = getattr(typing.get_origin(hint), "__name__", str(hint))
    return f"{name}[{', '.join(_type_name(a) for a in args)}]" if args else name


def _enc_hook(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in _ALLOWED_KINDS:
            raise TypeError(f"cannot send an array of dtype {obj.dtype}")
        arr = obj.astype(obj.dtype.newbyteorder("<"), order="C", copy=False)   # keeps a 0-d shape
        return {"dtype": arr.dtype.str, "shape": list(arr.shape), "data": arr.tobytes()}
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot encode {type(obj).__name__}")


def array_from_wire(obj: Any) -> np.ndarray:
    """Rebuilds an array from its wire map, checking dtype, shape and size before trusting it."""
    if not isinstance(obj, dict) or set(obj) != {"dtype", "shape", "data"}:
        raise DecodeError(f"expected an array map {{dtype, shape, data}}, got {type(obj).__name__}")
    name = obj["dtype"]
    try:                      # numpy reads lists, tuples and dicts as record types: only strings here
        dtype = np.dtype(name) if isinstance(name, str) else None
    except (TypeError, ValueError, SyntaxError):
        dtype = None
    if dtype is None:
        raise DecodeError(f"bad array dtype {name!r}: a numpy dtype string such as '<f8' is expected")
    shape = obj["shape"]
    if dtype.kind not in _ALLOWED_KINDS:
        raise DecodeError(f"array dtype {dtype} not allowed")
    if not isinstance(shape, list) or not all(type(n) is int and n >= 0 for n in shape):
        raise DecodeError(f"bad array shape {shape!r}")
    count = math.prod(shape)                          # exact: a hostile shape must not wrap around
    if count * dtype.itemsize > MAX_ARRAY_BYTES:
        raise DecodeError(f"array of {count * dtype.itemsize} bytes exceeds the {MAX_ARRAY_BYTES}-byte limit")
    data = obj["data"]
    if not isinstance(data, (bytes, bytearray, memoryview)) or len(data) != count * dtype.itemsize:
        raise DecodeError(f"array data has {len(data) if hasattr(data, '__len__') else '?'} bytes, "
                          f"shape {shape} × {dtype} needs {count * dtype.itemsize}")
    return np.frombuffer(data, dtype=dtype).reshape(shape)


def _dec_hook(typ: type, obj: Any) -> Any:
    if typ is np.ndarray:
        try:
            return array_from_wire(obj)
        except DecodeError as exc:
            raise msgspec.ValidationError(str(exc)) from None
    raise NotImplementedError(f"cannot decode into {typ}")


_ENCODER = msgspec.msgpack.Encoder(enc_hook=_enc_hook)
_DECODERS: dict[type, msgspec.msgpack.Decoder] = {}
_HEADER_DECODER = msgspec.msgpack.Decoder(tuple)


def encode(msg: msgspec.Struct) -> bytes:
    return _ENCODER.encode(msg)


def pack(value: Any) -> bytes:
    """msgpack of a plain value (maps, lists, numbers, strings; numpy turned into lists)."""
    return _ENCODER.encode(plain(value))


def decode(payload: bytes, cls: type[T], encoding: str | None = None, where: str = "") -> T:
    """Decodes `payload` as `cls`; checks the schema in `encoding` when given."""
    prefix = f"{where}: " if where else ""
    if encoding is not None:
        expected = encoding_of(cls)
        if encoding != expected:
            raise DecodeError(f"{prefix}schema {encoding!r} where {expected!r} was expected")
    decoder = _DECODERS.get(cls)
    if decoder is None:
        decoder = _DECODERS[cls] = msgspec.msgpack.Decoder(cls, dec_hook=_dec_hook)
    try:
        return decoder.decode(payload)
    except (msgspec.DecodeError, msgspec.ValidationError) as exc:
        raise DecodeError(f"{prefix}{schema_of(cls)}: {exc}") from None
    except RecursionError:                 # a few kB of nested arrays: reject, never crash the reader
        raise DecodeError(f"{prefix}{schema_of(cls)}: nested too deep to decode") from None


def pack_header(seq: int, source: str) -> bytes:
    """The attachment of a sample sent now: `[1, seq, t_ns, source]`, built without a Header object
    because it is on every publication's path."""
    return _ENCODER.encode((HEADER_VERSION, seq, time.time_ns(), source))


@dataclass(frozen=True)
class Header:
    """Sample metadata carried in the attachment: who sent it, when, and in what order."""
    seq: int
    t_ns: int
    source: str

    def pack(self) -> bytes:
        return _ENCODER.encode((HEADER_VERSION, self.seq, self.t_ns, self.source))

    @classmethod
    def unpack(cls, raw: bytes | None) -> "Header | None":
        if not raw:
            return None
        try:
            version, seq, t_ns, source = _HEADER_DECODER.decode(raw)[:4]
        except (msgspec.DecodeError, ValueError, TypeError):
            return None
        return cls(int(seq), int(t_ns), str(source)) if version == HEADER_VERSION else None


def plain(value: Any) -> Any:
    """Makes numpy values msgpack-able for RPC replies built from arbitrary values."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    return value
