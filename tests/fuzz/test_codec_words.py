"""Property tests of what every module parses: the msgpack codec over every registered schema, and
the words parser. Deterministic (derandomized, no example database) so the suite stays repeatable;
the strategies are built from the schemas' own type hints, so a new schema is covered unasked."""
from __future__ import annotations

import enum
import importlib
import math
import pkgutil
import types
import typing
from typing import Any

import msgspec
import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st
from hypothesis.extra import numpy as hnp

import shared.contracts
from shared.bus import WordsError, format_words, parse_words
from shared.bus.codec import DecodeError, array_from_wire, decode, encode, registered
from shared.bus.words import _atom

for _info in pkgutil.iter_modules(shared.contracts.__path__):          # every contract registers its schemas
    importlib.import_module(f"shared.contracts.{_info.name}")
SCHEMAS = sorted(registered())

FAST = settings(derandomize=True, database=None, deadline=None, max_examples=100,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

DTYPES = st.sampled_from(["<f8", "<f4", "<i8", "<i4", "<i2", "<u2", "|u1", "|i1", "|b1"])
ARRAYS = DTYPES.flatmap(lambda dt: hnp.arrays(np.dtype(dt), hnp.array_shapes(min_dims=0, max_dims=3, max_side=5)))
PLAIN = st.recursive(
    st.none() | st.booleans() | st.integers(-2**63, 2**64 - 1) | st.floats() | st.text(max_size=8)
    | st.binary(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12)
"""Any msgpack value a field typed `Any` may carry."""


def strategy(hint: Any) -> st.SearchStrategy[Any]:
    """Values of a schema field's type, numpy arrays included."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is typing.Annotated:
        return strategy(args[0])
    if hint is np.ndarray:
        return ARRAYS
    if hint is Any:
        return PLAIN
    if origin is typing.Literal:
        return st.sampled_from(args)
    if origin in (typing.Union, types.UnionType):
        return st.one_of([st.none() if a is type(None) else strategy(a) for a in args])
    if origin is list:
        return st.lists(strategy(args[0]), max_size=4)
    if origin is dict:
        return st.dictionaries(strategy(args[0]), strategy(args[1]), max_size=4)
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return st.sampled_from(list(hint))
    if isinstance(hint, type) and issubclass(hint, msgspec.Struct):
        return struct(hint)
    return {bool: st.booleans(), int: st.integers(-2**63, 2**63 - 1), float: st.floats(),
            str: st.text(max_size=12)}[hint]


def struct(cls: type[msgspec.Struct]) -> st.SearchStrategy[msgspec.Struct]:
    hints = typing.get_type_hints(cls, include_extras=True)
    fields = {f.name: strategy(hints[f.name]) for f in msgspec.structs.fields(cls)}
    return st.fixed_dictionaries(fields).map(lambda values: _build(cls, values)).filter(lambda v: v is not None)


def _build(cls: type[msgspec.Struct], values: dict[str, Any]) -> msgspec.Struct | None:
    """The message, or None when the schema's own checks refuse these values."""
    try:
        return cls(**values)
    except (ValueError, TypeError):
        return None


def same(a: Any, b: Any) -> bool:
    """Equal as the wire keeps them: arrays by dtype, shape and values, NaN equal to NaN."""
    if isinstance(a, np.ndarray):
        return (isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape
                and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))
    if isinstance(a, msgspec.Struct):
        return type(a) is type(b) and all(same(getattr(a, f), getattr(b, f)) for f in a.__struct_fields__)
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, (list, tuple)):
        return isinstance(b, list) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return a == b and type(a) is type(b)


@FAST
@given(schema=st.sampled_from(SCHEMAS), data=st.data())
def test_every_schema_round_trips_with_its_arrays(schema: str, data: st.DataObject) -> None:
    cls = registered()[schema]
    msg = data.draw(struct(cls))
    assert same(msg, decode(encode(msg), cls))


@FAST
@given(schema=st.sampled_from(SCHEMAS), payload=st.binary(max_size=64))
def test_random_bytes_raise_only_decode_error(schema: str, payload: bytes) -> None:
    """Random bytes are the schema's message (an empty map may be one) or a DecodeError, nothing else."""
    cls = registered()[schema]
    try:
        assert isinstance(decode(payload, cls, where="t/x"), cls)
    except DecodeError as exc:
        assert str(exc).startswith(f"t/x: {schema}")


WIRE_ARRAYS = st.fixed_dictionaries({
    "dtype": st.sampled_from(["<f8", ">f8", "|O", "<U4", "V8", "f8,i4", "<M8[s]", "", "x"]) | st.text(max_size=6)
    | st.integers(-2**63, 2**64 - 1) | PLAIN,
    "shape": st.lists(st.integers(-2, 2**64 - 1) | st.booleans(), max_size=4) | PLAIN,
    "data": st.binary(max_size=64) | PLAIN})
"""Array maps as a hostile sender writes them: any dtype, shape and data."""


@FAST
@given(schema=st.sampled_from(SCHEMAS), data=st.data())
def test_random_msgpack_raises_only_decode_error(schema: str, data: st.DataObject) -> None:
    """Maps with the schema's own field names (so validation goes deep) holding random values and
    hostile array maps: the result is the schema's message or a DecodeError, nothing else."""
    cls = registered()[schema]
    names = [f.name for f in msgspec.structs.fields(cls)]
    keys = st.sampled_from(names or ["-"]) | st.text(max_size=4)
    body = data.draw(st.dictionaries(keys, PLAIN | WIRE_ARRAYS, max_size=8))
    try:
        assert isinstance(decode(msgspec.msgpack.encode(body), cls, where="t/x"), cls)
    except DecodeError:
        pass


@FAST
@given(st.data())
def test_hostile_array_maps_raise_only_decode_error(data: st.DataObject) -> None:
    wire = data.draw(WIRE_ARRAYS)
    try:
        arr = array_from_wire(wire)
    except DecodeError:
        return
    assert arr.dtype.kind in "biuf" and arr.nbytes == len(wire["data"])


# -- words ---------------------------------------------------------------------------------------
WORDS_TEXT = st.text(alphabet=st.sampled_from(list("()\"'\\ \t\nab1.-e") + ["é", "\x00"]), max_size=40) | st.text()
"""Text dense in what the grammar treats specially (brackets, quotes, escapes, numbers)."""


@settings(FAST, max_examples=250)
@given(text=WORDS_TEXT)
def test_random_text_raises_only_words_error(text: str) -> None:
    try:
        words = parse_words(text, max_words=8)
    except WordsError:
        return
    assert isinstance(words, list)


WORD = st.recursive(
    st.integers(-10**12, 10**12) | st.floats(allow_nan=False, allow_infinity=False, width=32)
    | st.text(st.characters(blacklist_characters="()", blacklist_categories=["Cs"]), max_size=8)
      .filter(lambda s: isinstance(_atom(s), str)),
    lambda inner: st.lists(inner, max_size=4), max_leaves=10)
"""What the grammar can carry: numbers, strings that do not read as numbers, nested lists (a
string with a bracket cannot be written: brackets split words even inside quotes)."""


def close(a: Any, b: Any) -> bool:
    """Parsed back as written: floats to format_words' 6 significant digits."""
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(close(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return isinstance(b, (int, float)) and math.isclose(a, b, rel_tol=1e-5, abs_tol=1e-30)
    return a == b and type(a) is type(b)


@FAST
@given(words=st.lists(WORD, max_size=6))
def test_words_re_render_and_re_parse_equal(words: list[Any]) -> None:
    text = " ".join(format_words(w) for w in words)
    assert close(words, parse_words(text)), text
