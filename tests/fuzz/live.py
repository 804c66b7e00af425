"""A live fuzzer: bad input on every key a running app's modules listen to, and the robot watched.

What each module declares in its `@meta/<name>` reply is the attack surface: every key it
subscribes to (wildcards expanded to the robot's parts and the scene's objects) gets random
bytes, random msgpack, other schemas, and its own schema with bad values (NaN/inf, huge, wrong
lengths and dtypes, out-of-range joint indices, bounded large arrays) under right and wrong
encodings; every word RPC key gets random commands built from its own `help` reply (lifecycle
words left out), numbers such as NaN and 1e308, lists, text and oversized requests; every typed
RPC key gets what a stream key gets, as a query. Keys are fuzzed one after another, so what goes
wrong is put down to the key being fuzzed and to the last sample before it that its module could
take (with the others taken just before: a board reads only the newest state). Sample i of a key
is drawn from its own generator (`seed/key/i`), so any failing payload is rebuilt from the seed
alone (`Fuzzer.sample(key, i)`; `benchmarks/fuzz_stress.py --replay KEY:I` sends it again).

Left out on purpose: lifecycle words (`LIFECYCLE`) and commands that declare a long timeout
(`wait`: it blocks its key until a motion ends, by design).

While it runs, the watch checks what matters on the robot path: every module alive and never
restarted (the supervisor's `status`), every word RPC key answering `help` and every typed key
answering a malformed request, every part's state streams still publishing, every position the
simulator or a board publishes finite and within the joint's limits, every setpoint a module
sends the simulator finite and within limits, and no request answered with "internal error".
"""
from __future__ import annotations

import enum
import functools
import importlib
import math
import pkgutil
import random
import re
import subprocess
import sys
import threading
import time
import types
import typing
import uuid
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import msgspec
import numpy as np
import zenoh

from modules.supervisor.app import SUPERVISOR_NAME, check_app, read_app
from shared import contracts
from shared.bus import BusSettings, Node, RpcError, free_endpoint
from shared.bus.codec import DecodeError, Header, decode, describe, encode, encoding_of, registered
from shared.bus.messages import RpcRequest
from shared.bus.words import format_words, parse_words
from shared.contracts import estop, keys
from shared.contracts.board import JointCommand, JointState, Mode
from shared.contracts.sim import SceneState
from shared.robot import Part, load_robot
from tests.support import ROOT, interrupt

FUZZER = "fuzzer"
"""The fuzzer's source name in the headers it sends: the watch never mistakes its samples for a module's."""
LIFECYCLE = ("quit", "stop", "restart", "reset", "stos", "pause")
"""Words that end, restart, reset or stop a module, the robot or the clock: left out of every request."""
BAD_FLOATS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 1e12, -1e12, 5e-324, -0.0)
BAD_INTS = (-1, -2**31, 2**31, 2**63 - 1, -2**63, 2**64 - 1)
POSITION_TOLERANCE = 1.0
"""deg beyond a soft limit still counted within: the simulator's joint stops are springs, not walls."""
STREAM_SILENCE = 3.0
"""s without a sample after which a state stream counts as stopped."""
ANSWER_WITHIN = 2.0
"""s in which a key must answer `help` (or a malformed typed request) after its fuzzing."""
SUSPECTS = 0.05
"""s before a violation whose samples are all suspects (a state stream runs at 100 Hz)."""
_SHAPE = re.compile(r"^\(([^)]*)\)")
for _contract in pkgutil.iter_modules(contracts.__path__):   # every schema a module may speak, registered
    importlib.import_module(f"{contracts.__name__}.{_contract.name}")


# -- samples ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Sample:
    """One payload for one key, as sent: the bytes, the encoding and attachment given (None: none)."""
    key: str
    index: int
    what: str                    # its kind, e.g. "words/msgpack", "schema-bad-values/right-encoding"
    payload: bytes
    encoding: str | None
    attachment: bytes | None = None
    words: list[Any] | None = None   # the request's words, for word RPC samples

    def describe(self, limit: int = 160) -> str:
        """Short enough for a table, enough to see what it was (the seed rebuilds it whole)."""
        if self.words is not None:
            body = format_words(self.words)
        else:
            try:
                body = repr(msgspec.msgpack.decode(self.payload))
            except (msgspec.DecodeError, ValueError, TypeError):
                body = self.payload[:60].hex()
        body = body if len(body) <= limit else f"{body[:limit]}… ({len(self.payload)} bytes)"
        return f"#{self.index} {self.what} enc={self.encoding} {body}"


def _random_float(rng: random.Random, bad: bool) -> float:
    if bad and rng.random() < 0.6:
        return rng.choice(BAD_FLOATS)
    return rng.choice((rng.uniform(-200, 200), rng.uniform(-5, 5), 0.0))


def _random_int(rng: random.Random, bad: bool, dof: int) -> int:
    if bad and rng.random() < 0.6:
        return rng.choice(BAD_INTS + (dof, dof + 1))
    return rng.randrange(0, max(dof, 1))


def _random_text(rng: random.Random, n: int) -> str:
    """n characters, quotes, brackets and non-ASCII among them; a long one repeats a short one (cheap)."""
    alphabet = "abcxyz019 ()\"'\\-.,;#é€\x00\n\t"
    if n > 64:
        return (_random_text(rng, 64) * (n // 64 + 1))[:n]
    return "".join(rng.choices(alphabet, k=n))


def random_value(rng: random.Random, depth: int = 0) -> Any:
    """Any msgpack value: nested lists and maps, ext types, extreme numbers, bytes and text."""
    kind = rng.randrange(10 if depth < 3 else 7)
    if kind == 0:
        return None
    if kind == 1:
        return rng.random() < 0.5
    if kind == 2:
        return rng.choice(BAD_INTS + (0, 1, rng.randrange(-1000, 1000)))
    if kind == 3:
        return _random_float(rng, True)
    if kind == 4:
        return _random_text(rng, rng.randrange(0, 40))
    if kind == 5:
        return rng.randbytes(rng.randrange(0, 40))
    if kind == 6:
        return msgspec.msgpack.Ext(rng.randrange(-128, 128), rng.randbytes(rng.randrange(0, 16)))
    if kind in (7, 8):
        return [random_value(rng, depth + 1) for _ in range(rng.randrange(0, 8))]
    return {rng.choice(("dtype", "shape", "data", "mode", "values", "words", _random_text(rng, 4))):
            random_value(rng, depth + 1) for _ in range(rng.randrange(0, 6))}


class Values:
    """Values of a registered message's fields, from its type hints: valid ones, or bad (NaN, huge,
    wrong lengths and dtypes, out-of-range indices) when `bad`. Arrays take the shape their
    contract documents (`(P, J)`, `(B, T, J)`), J being the part's joints."""

    def __init__(self, rng: random.Random, dof: int, names: list[str], bad: bool) -> None:
        self.rng, self.dof, self.names, self.bad = rng, dof, names, bad

    def message(self, cls: type[msgspec.Struct]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name, required, hint, doc in _fields(cls):
            if not required and self.rng.random() < 0.3:
                continue                                 # a default left out, as senders do
            if self.bad and self.rng.random() < 0.05:
                continue                                 # a required field missing
            out[name] = self.value(hint, doc)
        return out

    def value(self, hint: Any, doc: str = "") -> Any:
        rng, bad = self.rng, self.bad and self.rng.random() < 0.5
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        if origin is typing.Annotated:
            return self.value(args[0], doc)
        if origin in (typing.Union, types.UnionType):
            return self.value(rng.choice(args), doc)
        if hint is type(None):
            return None
        if bad and rng.random() < 0.1:
            return random_value(rng)                     # the wrong type altogether
        if hint is np.ndarray:
            return self.array(doc, bad)
        if isinstance(hint, type) and issubclass(hint, enum.Enum):
            return _random_text(rng, 4) if bad and rng.random() < 0.3 else rng.choice(list(hint)).value
        if isinstance(hint, type) and issubclass(hint, msgspec.Struct):
            return self.message(hint)
        if hint is bool:
            return rng.random() < 0.5
        if hint is int:
            return _random_int(rng, bad, self.dof)
        if hint is float:
            return _random_float(rng, bad)
        if hint is str:
            if bad and rng.random() < 0.3:
                return _random_text(rng, rng.choice((0, 5, 5000)))
            return rng.choice(self.names + [""])
        if origin is list:
            if bad and rng.random() < 0.3:           # empty, one, or a long list (one value repeated: cheap)
                return [self.value(args[0] if args else Any)] * rng.choice((0, 1, 1000))
            n = rng.randrange(1, self.dof + 1)
            if args and args[0] is int:
                return rng.sample(range(self.dof), n)     # joint indices, each once
            return [self.value(args[0] if args else Any) for _ in range(n)]
        if origin is dict:
            return {rng.choice(self.names + ["x"]): self.value(args[1]) for _ in range(rng.randrange(0, 3))}
        return random_value(rng)

    def array(self, doc: str, bad: bool) -> dict[str, Any]:
        """An array's wire map; bad ones have wrong shapes, dtypes, large (bounded) sizes or NaN/inf."""
        rng = self.rng
        m = _SHAPE.match(doc)
        symbols = [s.strip() for s in m.group(1).split(",") if s.strip()] if m else ["J"]
        shape = [self.dof if s in ("J", "dof") else rng.randrange(1, 4) if s == "B" else rng.randrange(2, 6)
                 for s in symbols]
        dtype = np.dtype("<f8")
        if bad:
            choice = rng.randrange(5)
            if choice == 0:
                shape[rng.randrange(len(shape))] = rng.choice((0, 1, max(self.dof - 1, 0), self.dof + 1))
            elif choice == 1:
                shape = [rng.randrange(1, 5) for _ in range(rng.choice((0, 1, 2, 4)))]
            elif choice == 2:                            # large, well under the codec's cap
                shape = [rng.choice((10_000, 100_000)) // max(int(np.prod(shape[1:])), 1)] + shape[1:]
            elif choice == 3:
                dtype = np.dtype(rng.choice(("<i8", "<f4", "|u1", "|b1", ">f8", "<u8")))
        count = int(np.prod(shape)) if shape else 1
        data = np.asarray([rng.uniform(-100, 100) for _ in range(min(count, 64))] or [0.0])
        data = np.resize(data, count) if count else np.zeros(0)
        if bad and count and rng.random() < 0.6:
            for _ in range(rng.randrange(1, 3)):
                data[rng.randrange(count)] = rng.choice(BAD_FLOATS)
        with np.errstate(invalid="ignore", over="ignore"):     # NaN/inf cast to integers: garbage, as wanted
            data = data.astype(dtype)
        if bad and rng.random() < 0.1:                   # a map that lies about its data
            return {"dtype": dtype.str, "shape": shape, "data": rng.randbytes(rng.randrange(0, 64))}
        return {"dtype": dtype.str, "shape": list(shape), "data": data.tobytes()}


@functools.cache
def _fields(cls: type[msgspec.Struct]) -> tuple[tuple[str, bool, Any, str], ...]:
    """(name, required, type hint, documented shape) of each field, read once per message type."""
    hints = typing.get_type_hints(cls, include_extras=True)
    shapes = {doc.name: doc.what for doc in describe(cls)}
    return tuple((f.name, f.required, hints[f.name], shapes.get(f.name, "")) for f in msgspec.structs.fields(cls))


@functools.cache
def _schemas() -> tuple[type[msgspec.Struct], ...]:
    """The messages of the shared contracts, in schema order: the same draw whatever else a process imported."""
    return tuple(cls for name, cls in sorted(registered().items()) if cls.__module__.startswith("shared."))


def _attachment(rng: random.Random) -> bytes | None:
    choice = rng.randrange(5)
    if choice < 2:
        return None
    if choice < 4:
        return Header(rng.randrange(2**32), time.time_ns(), FUZZER).pack()
    return rng.randbytes(rng.randrange(0, 24))


def _encoding(rng: random.Random, right: str) -> tuple[str | None, str]:
    """The encoding a sample is sent with, and what it is for the report."""
    choice = rng.random()
    if choice < 0.6:
        return right, "right-encoding"
    if choice < 0.75:
        return encoding_of(rng.choice(_schemas())), "other-schema-encoding"
    if choice < 0.82:
        return "text/plain", "text-encoding"
    if choice < 0.92:
        return None, "no-encoding"
    return rng.choice(("application/msgpack", "application/msgpack;cgda.JointCommand/99", "zenoh/bytes",
                       "application/msgpack;" + _random_text(rng, 8))), "garbage-encoding"


def schema_sample(rng: random.Random, key: str, index: int, cls: type[msgspec.Struct], dof: int,
                  names: list[str]) -> Sample:
    """A payload for a key carrying `cls`: random bytes or msgpack, another schema, or `cls` itself
    with valid or bad values."""
    encoding, how = _encoding(rng, encoding_of(cls))
    kind = rng.random()
    if kind < 0.1:
        what, payload = "random-bytes", rng.randbytes(rng.choice((0, 1, 7, 64, 1000)))
    elif kind < 0.2:
        what, payload = "random-msgpack", msgspec.msgpack.encode(random_value(rng))
    elif kind < 0.35:
        other = rng.choice([c for c in _schemas() if c is not cls])
        what = f"wrong-schema:{other.__name__}"
        payload = msgspec.msgpack.encode(Values(rng, dof, names, bad=False).message(other))
    elif kind < 0.55:
        what, payload = "schema-valid", msgspec.msgpack.encode(Values(rng, dof, names, bad=False).message(cls))
    else:
        what, payload = "schema-bad-values", msgspec.msgpack.encode(Values(rng, dof, names, bad=True).message(cls))
    return Sample(key, index, f"{what}/{how}", payload, encoding, _attachment(rng))


# -- word requests --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Command:
    """One entry of a key's `help`: its literal words, its arguments (placeholder, optional), its timeout."""
    words: tuple[str, ...]
    args: tuple[tuple[str, bool], ...]
    timeout: float


def _placeholders(tokens: list[str]) -> tuple[tuple[str, bool], ...]:
    """A usage's arguments: `J`, `[T]` (optional), `(V0 V1 …)` as "list:V", `((KEY VALUE) …)` as "pairs"."""
    out: list[tuple[str, bool]] = []
    depth, optional = 0, False
    for token in tokens:
        if depth:
            depth += token.count("(") - token.count(")")
            continue
        optional = optional or token.startswith("[")
        name = token.strip("[]")
        if name.startswith("("):
            out.append(("pairs" if name.startswith("((") else f"list:{name.lstrip('(')[:1]}", optional))
            depth = name.count("(") - name.count(")")
        else:
            out.append((name, optional))
        optional = optional and not token.endswith("]")
    return tuple(out)


class Words:
    """What a word RPC key's `help` reply offers to build requests from: its commands (lifecycle and
    long-running ones left out) and every word its usages and help texts name (`pos|vel|torq`)."""

    def __init__(self, help_reply: list[list[Any]]) -> None:
        every: list[Command] = []
        pool: set[str] = set()
        for usage, text, declaration in help_reply:
            tokens = str(usage).split()
            literal = tuple(t for t in _leading(tokens))
            every.append(Command(literal, _placeholders(tokens[len(literal):]),
                                 float(declaration.get("timeout", 2.0))))
            pool.update(literal)
            for token in str(text).split() + tokens:
                if "|" in token:
                    pool.update(w.strip("(),.;") for w in token.split("|"))
        self.every = every
        self.commands = [c for c in every if not set(c.words) & set(LIFECYCLE) and c.timeout <= ANSWER_WITHIN]
        self.pool = sorted(w for w in pool if w and w not in LIFECYCLE)

    def excluded(self, words: list[Any]) -> bool:
        """True when `words` would run a left-out command (the longest leading match, as dispatch does)."""
        head = [str(w) for w in words]
        best = max((c for c in self.every if tuple(head[:len(c.words)]) == c.words),
                   key=lambda c: len(c.words), default=None)
        return best is not None and best not in self.commands


def _leading(tokens: list[str]) -> Iterator[str]:
    for t in tokens:
        if not re.fullmatch(r"[a-z][a-z0-9_]*", t):
            return
        yield t


def _argument(rng: random.Random, words: Words, dof: int, depth: int = 0) -> Any:
    kind = rng.randrange(9 if depth < 2 else 6)
    if kind == 0:
        return _random_float(rng, bad=True)
    if kind == 1:
        return _random_int(rng, bad=rng.random() < 0.5, dof=dof)
    if kind == 2:
        return rng.uniform(-150, 150)
    if kind == 3:
        return rng.choice(words.pool) if words.pool else "x"
    if kind == 4:
        return _random_text(rng, rng.randrange(0, 12))
    if kind == 5:
        return rng.choice(BAD_INTS)
    if kind == 6 and rng.random() < 0.05:
        return [rng.uniform(-1e3, 1e3) for _ in range(rng.choice((1000, 5000)))]   # a large list
    return [_argument(rng, words, dof, depth + 1) for _ in range(rng.choice((0, dof - 1, dof, dof + 1, 3)))]


def _typed_argument(rng: random.Random, placeholder: str, words: Words, dof: int, names: list[str]) -> Any:
    """An argument of the kind its placeholder names (a joint, a mode word, a list of values), often
    plausible so that commands get past parsing, often bad, now and then anything at all."""
    if rng.random() < 0.2:
        return _argument(rng, words, dof)
    if placeholder == "J":
        return rng.randrange(dof) if rng.random() < 0.7 else _random_int(rng, True, dof)
    if placeholder.isalpha() and placeholder in ("MODE", "KEY", "OBJ", "PART", "ID"):
        return rng.choice(words.pool + names if rng.random() < 0.8 else [_random_text(rng, 5)])
    if placeholder == "pairs":
        return [[rng.choice(words.pool or ["x"]), _random_float(rng, rng.random() < 0.5)]
                for _ in range(rng.randrange(0, 4))]
    if placeholder.startswith("list:"):
        n = dof if rng.random() < 0.7 else rng.choice((0, 1, dof - 1, dof + 1, 1000))
        if placeholder == "list:M":
            return [rng.choice(words.pool or ["x"]) for _ in range(n)]
        bad = rng.random() < 0.5
        return [_random_float(rng, bad and rng.random() < 0.3) for _ in range(n)]
    return _random_float(rng, rng.random() < 0.7)     # mostly bad: a plausible pose costs an IK search


def word_sample(rng: random.Random, key: str, index: int, words: Words, dof: int, names: list[str]) -> Sample:
    """A request for a word RPC key: a command of its `help` with random arguments (or random words),
    as msgpack or text; now and then malformed, oversized or with too many words."""
    for _ in range(50):
        kind = rng.random()
        head = list(rng.choice(words.commands).words) if words.commands else ["help"]
        if kind < 0.02:      # oversized: above any ordinary command's limit
            size = rng.choice((70_000, 300_000, 1_100_000))
            if rng.random() < 0.5:
                text = " ".join(head) + " 1" * (size // 2)
                return Sample(key, index, "oversized/text", text.encode(), "text/plain",
                              words=head + [f"1 × {size // 2}"])
            request = head + [[1.0] * (size // 9)]
            return Sample(key, index, "oversized/msgpack", msgspec.msgpack.encode({"words": request}),
                          encoding_of(RpcRequest), words=head + [f"[1.0 × {size // 9}]"])
        if kind < 0.04:      # many words, under the size limit
            request = head + [0] * rng.choice((1000, 20_000))
            return Sample(key, index, "many-words/msgpack", msgspec.msgpack.encode({"words": request}),
                          encoding_of(RpcRequest), words=request[:4] + [f"… {len(request)} words"])
        if kind < 0.09:      # malformed text or bytes
            if rng.random() < 0.5:
                text = rng.choice(words.pool or ["x"]) + " " + _random_text(rng, rng.randrange(1, 40))
                try:
                    if words.excluded(parse_words(text)):
                        continue
                except ValueError:
                    pass
                return Sample(key, index, "malformed/text", text.encode("utf-8", "surrogatepass"), "text/plain",
                              words=[text])
            payload = rng.choice((rng.randbytes(rng.randrange(0, 64)), msgspec.msgpack.encode(random_value(rng))))
            return Sample(key, index, "malformed/msgpack", payload, rng.choice((encoding_of(RpcRequest), None)))
        if kind < 0.85 and words.commands:
            cmd = rng.choice(words.commands)
            request = list(cmd.words) + [_typed_argument(rng, a, words, dof, names) for a, optional in cmd.args
                                         if not optional or rng.random() < 0.5]
            if rng.random() < 0.15:    # one argument too many or too few
                request = request[:-1] if rng.random() < 0.5 and len(request) > len(cmd.words) else \
                    request + [_argument(rng, words, dof)]
        else:
            request = [rng.choice(words.pool or ["x"]) for _ in range(rng.randrange(1, 4))] + \
                      [_argument(rng, words, dof) for _ in range(rng.randrange(0, 4))]
        if words.excluded(request):
            continue
        if rng.random() < 0.3:
            text = format_words(request)
            try:
                if words.excluded(parse_words(text)):
                    continue
            except ValueError:
                pass
            return Sample(key, index, "words/text", text.encode(), "text/plain", words=request)
        return Sample(key, index, "words/msgpack", msgspec.msgpack.encode({"words": request}),
                      encoding_of(RpcRequest), words=request)
    return Sample(key, index, "words/msgpack", msgspec.msgpack.encode({"words": ["help"]}),
                  encoding_of(RpcRequest), words=["help"])


def _accepted(sample: Sample, cls: type[msgspec.Struct]) -> bool:
    """True when a subscriber of `cls` takes the sample (right encoding, decodes), so it may have acted."""
    try:
        decode(sample.payload, cls, sample.encoding or "zenoh/bytes")
    except DecodeError:
        return False
    return True


# -- the app under test ---------------------------------------------------------------------------
class App:
    """An app run by its supervisor on a fresh loopback port and namespace, ended by its pid."""

    def __init__(self, app_file: Path, run_dir: Path, ready_timeout: float = 90.0) -> None:
        self.prefix = check_app(read_app(app_file), app_file).prefix
        self.endpoint, self.namespace = free_endpoint(), f"fuzz-{uuid.uuid4().hex[:8]}"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "modules.supervisor", str(app_file), "--run-dir", str(run_dir),
             "--listen", self.endpoint, "--namespace", self.namespace],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self.lines: list[bytes] = []
        self._reader = threading.Thread(target=lambda: self.lines.extend(iter(self.proc.stdout.readline, b"")),
                                        daemon=True)
        self._reader.start()
        self.node: Node | None = None
        try:
            self._wait_ready(ready_timeout)
            self.node = Node(FUZZER, BusSettings(connect=(self.endpoint,), namespace=self.namespace,
                                                 prefix=self.prefix), presence=False)
        except BaseException:
            self.close()
            raise

    def _wait_ready(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"the supervisor exited ({self.proc.returncode}):\n{self.output()}")
            if b"modules ready" in b"".join(self.lines):
                return
            time.sleep(0.1)
        raise AssertionError(f"the app was not ready within {timeout} s:\n{self.output()}")

    def status(self) -> dict[str, Any]:
        return self.node.client(keys.module_rpc(SUPERVISOR_NAME), timeout=ANSWER_WITHIN).call("status")

    def output(self, last: int = 60) -> str:
        return b"".join(self.lines[-last:]).decode(errors="replace")

    def close(self) -> None:
        if self.node is not None:
            self.node.close()
        interrupt(self.proc, 20)
        self._reader.join(timeout=3)

    def __enter__(self) -> "App":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# -- the watch ----------------------------------------------------------------------------------------
class Watch:
    """What the modules publish on the robot path, checked sample by sample while the fuzzer runs:
    positions in the states of the simulator and the boards, setpoints modules send the simulator."""

    def __init__(self, node: Node, prefix: str, parts: dict[str, Part], modules: set[str],
                 streams: list[str] | None = None) -> None:
        self.parts, self.modules = parts, modules
        self.spoofed: set[str] = set()   # parts whose hardware state the fuzzer is faking right now
        self.problems: list[tuple[float, str]] = []
        self.last: dict[str, float] = {}
        self._lock = threading.Lock()
        self.streams = streams if streams is not None else \
            [keys.hw_state(prefix, p) for p in parts] + [keys.part_state(prefix, p) for p in parts]
        """The parts' state keys: each is checked and must keep publishing."""
        self._subs = [node.session.declare_subscriber(f"{prefix}/**/state", self._on_state),
                      node.session.declare_subscriber(keys.hw_setpoint(prefix, "*"), self._on_setpoint),
                      # history: a token's removal reaches only a subscriber that saw it declared
                      node.session.liveliness().declare_subscriber("@alive/*", self._on_presence, history=True)]

    def _on_presence(self, sample: zenoh.Sample) -> None:
        """A module leaving the bus is a crash (the fuzzer never asks one to quit): flagged when it happens."""
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        if sample.kind == zenoh.SampleKind.DELETE and name in self.modules:
            self._flag(f"module {name} left the bus")

    def _from_module(self, sample: zenoh.Sample) -> str | None:
        """The module that sent it, or None for the fuzzer's own samples (and anyone else's)."""
        header = Header.unpack(sample.attachment.to_bytes() if sample.attachment is not None else None)
        return header.source if header is not None and header.source in self.modules else None

    def _flag(self, text: str) -> None:
        with self._lock:
            if len(self.problems) < 1000:
                self.problems.append((time.monotonic(), text))

    def _on_state(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if key not in self.streams or (source := self._from_module(sample)) is None:
            return
        part = self.parts[key.split("/")[-2]]
        try:
            state = decode(sample.payload.to_bytes(), JointState, str(sample.encoding), where=key)
        except DecodeError as exc:
            return self._flag(f"{source} published an undecodable state: {exc}")
        self.last[key] = time.monotonic()
        position = np.asarray(state.position, float)
        if list(state.names) != list(part.joint_names) or position.shape != (part.dof,):
            return self._flag(f"{key} from {source}: names {state.names} / shape {position.shape}, "
                              f"expected {list(part.joint_names)}")
        for name in ("position", "velocity", "torque"):
            values = np.asarray(getattr(state, name), float)
            if (bad := np.flatnonzero(~np.isfinite(values))).size:
                return self._flag(f"{key} from {source}: {name}[{bad[0]}] = {values[bad[0]]}")
        if not (key.split("/")[-2] in self.spoofed and "/hw/" not in key):   # a board reports what its
            self._limits(key, source, part, position, range(part.dof), "position")   # hardware says

    def _limits(self, key: str, source: str, part: Part, values: np.ndarray, joints: Any, what: str) -> None:
        for v, j in zip(values, joints):
            joint = part.joints[j]
            if not joint.lower - POSITION_TOLERANCE <= v <= joint.upper + POSITION_TOLERANCE:
                return self._flag(f"{key} from {source}: {what} of joint {j} ({joint.name}) = {v:.6g} deg, "
                                  f"limits [{joint.lower:g}, {joint.upper:g}]")

    def _on_setpoint(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if (source := self._from_module(sample)) is None:
            return
        part = self.parts.get(key.split("/")[-2])
        try:
            cmd = decode(sample.payload.to_bytes(), JointCommand, str(sample.encoding), where=key)
        except DecodeError as exc:
            return self._flag(f"{source} sent the simulator an undecodable setpoint: {exc}")
        if part is None:
            return self._flag(f"{source} sent a setpoint to unknown part {key}")
        values = np.asarray(cmd.values, float)
        joints = list(range(part.dof)) if cmd.joints is None else list(cmd.joints)
        if len(joints) != len(values) or not all(0 <= j < part.dof for j in joints):
            return self._flag(f"{key} from {source}: {len(values)} values for joints {joints[:10]}")
        if (bad := np.flatnonzero(~np.isfinite(values))).size:
            return self._flag(f"{key} from {source}: {cmd.mode.value} value of joint {joints[bad[0]]} = "
                              f"{values[bad[0]]}")
        if cmd.mode in (Mode.POS, Mode.POSD):
            self._limits(key, source, part, values, joints, f"{cmd.mode.value} setpoint")
        limit = {Mode.VEL: lambda j: j.max_velocity, Mode.TORQ: lambda j: j.max_torque}.get(cmd.mode)
        for v, j in zip(values, joints) if limit else ():
            top = limit(part.joints[j])
            if top > 0 and abs(v) > top * 1.01:
                return self._flag(f"{key} from {source}: {cmd.mode.value} setpoint of joint {j} = {v:.6g}, "
                                  f"beyond ±{top:g}")

    def silent(self, since: float) -> list[str]:
        """State streams without a sample after `since` (monotonic), waiting up to STREAM_SILENCE."""
        deadline = time.monotonic() + STREAM_SILENCE
        while time.monotonic() < deadline:
            quiet = [k for k in self.streams if self.last.get(k, -math.inf) <= since]
            if not quiet:
                return []
            time.sleep(0.02)
        return [k for k in self.streams if self.last.get(k, -math.inf) <= since]

    def since(self, t: float) -> list[tuple[float, str]]:
        with self._lock:
            return [p for p in self.problems if p[0] >= t]

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()


# -- the fuzzer -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Target:
    key: str
    kind: str                    # "sub" (publish to it), "words" (word RPC), "typed" (typed RPC)
    cls: type[msgspec.Struct] | None
    module: str
    words: Words | None = None
    dof: int = 6


def _kind(text: str) -> str:
    """A failure's text without its numbers and lists: what it is, not where it happened."""
    return re.sub(r"\[.*?\]|\(.*?\)|[-+]?(?:\d[\d.]*(?:e[-+]?\d+)?|nan|inf)\b", "#", text)


@dataclass(frozen=True)
class Failure:
    text: str
    sample: Sample | None        # the sample it is put down to: the last one sent before it
    suspects: str = ""           # the samples sent just before it, any of which may have caused it

    def line(self) -> str:
        return f"{self.text} ← {self.sample.describe() if self.sample else 'after the samples'}{self.suspects}"


@dataclass
class Row:
    """One key's line of the report."""
    target: Target
    samples: int = 0
    answered: int = 0
    failures: list[Failure] = field(default_factory=list)
    seconds: float = 0.0

    def fail(self, text: str, sample: Sample | None, suspects: str = "") -> None:
        self.failures.append(Failure(text, sample, suspects))

    def distinct(self) -> list[Failure]:
        """The first failure of each kind (the same text up to its numbers)."""
        seen: dict[str, Failure] = {}
        for f in self.failures:
            seen.setdefault(_kind(f.text), f)
        return list(seen.values())


@dataclass
class Report:
    seed: int
    rows: list[Row]
    final: list[str]             # what the checks after the whole run found

    @property
    def failures(self) -> int:
        return sum(len(r.failures) for r in self.rows) + len(self.final)

    def table(self) -> str:
        """Samples and failures per key, then each kind of failure with the sample it is put down to."""
        lines = [f"live fuzz, seed {self.seed}: {sum(r.samples for r in self.rows)} samples on {len(self.rows)} keys, "
                 f"{self.failures} failures",
                 f"{'key':44} {'kind':6} {'samples':>7} {'answered':>8} {'failures':>8} {'s':>5}"]
        for r in self.rows:
            answered = str(r.answered) if r.target.kind != "sub" else "-"
            lines.append(f"{r.target.key:44} {r.target.kind:6} {r.samples:7d} {answered:>8} {len(r.failures):8d} "
                         f"{r.seconds:5.1f}")
        for r in self.rows:
            lines += [f"{r.target.key}: {f.line()}" for f in r.distinct()]
        lines += [f"after the run: {text}" for text in self.final]
        return "\n".join(lines)


class Fuzzer:
    """Fuzzes every key of a running app's modules, one key after another, with the watch on."""

    def __init__(self, app: App, robot: str = "teo", seed: int = 0, in_flight: int = 4) -> None:
        self.app, self.node, self.seed, self.in_flight = app, app.node, seed, in_flight
        self.robot, self.prefix = load_robot(robot), app.prefix
        self.modules = self._live()
        published = {k for info in self.modules.values() for k in info["keys"]["pub"]}
        streams = [k for p in self.robot.parts for k in (keys.hw_state(self.prefix, p), keys.part_state(self.prefix, p))
                   if k in published]
        self.parts = {p: self.robot.parts[p] for p in sorted({k.split("/")[-2] for k in streams})}
        self.names = sorted(set(self.robot.parts) | self._objects())
        self.targets = self._targets()
        self.watch = Watch(self.node, self.prefix, self.parts, set(self.modules), streams)

    def _live(self) -> dict[str, dict[str, Any]]:
        """Every module of the app with what it declares (a young session may miss some at first)."""
        deadline = time.monotonic() + 10
        while True:
            found = self.node.live_modules(timeout=2.0)
            if all(r["id"] in found for r in self.app.status()["modules"]) or time.monotonic() > deadline:
                return found
            time.sleep(0.1)

    def _objects(self) -> set[str]:
        """The scene's object names, when a simulator publishes its scene (for wildcard keys)."""
        sub = self.node.subscriber(keys.scene_state(self.prefix), SceneState)
        scene = sub.recv(timeout=3.0)
        return set(scene.objects) if scene else set()

    def _expand(self, key: str) -> list[str]:
        """A subscribed key expression as the concrete keys it takes: each `*` chunk as every part,
        object and chunk any module declares there."""
        if "*" not in key:
            return [key]
        declared = {k for info in self.modules.values() for kind in info["keys"].values() for k in kind}
        chunks = key.split("/")
        found: set[str] = set()
        for i, chunk in enumerate(chunks):
            if chunk == "*":
                found |= {"/".join(chunks[:i] + [n] + chunks[i + 1:]) for n in self.names}
        found |= {k for k in declared if "*" not in k and zenoh.KeyExpr(key).intersects(zenoh.KeyExpr(k))}
        return sorted(k for k in found if "*" not in k and zenoh.KeyExpr(key).intersects(zenoh.KeyExpr(k)))

    def _dof(self, key: str) -> int:
        part = next((p for p in self.robot.parts if f"/{p}/" in f"/{key}/"), None)
        return self.robot.parts[part].dof if part else max(p.dof for p in self.robot.parts.values())

    def _targets(self) -> list[Target]:
        schemas = registered()
        out: dict[str, Target] = {}
        for module, info in sorted(self.modules.items()):
            for key, schema in info["schemas"]["sub"].items():
                for concrete in self._expand(key):
                    out.setdefault(concrete, Target(concrete, "sub", schemas.get(schema), module,
                                                    dof=self._dof(concrete)))
            for key, schema in info["schemas"]["rpc"].items():
                if schemas.get(schema) is RpcRequest:
                    words = Words(self.node.client(key, timeout=5.0).call("help"))
                    out[key] = Target(key, "words", RpcRequest, module, words, self._dof(key))
                else:
                    out[key] = Target(key, "typed", schemas.get(schema), module, dof=self._dof(key))
        return list(out.values())

    def sample(self, key: str, index: int) -> Sample:
        """Sample `index` of `key`, the same on every run of this seed."""
        target = next(t for t in self.targets if t.key == key)
        rng = random.Random(f"{self.seed}/{key}/{index}")
        if target.kind == "words":
            return word_sample(rng, key, index, target.words, target.dof, self.names)
        cls = target.cls or rng.choice(_schemas())    # a raw subscriber takes any schema
        return schema_sample(rng, key, index, cls, target.dof, self.names)

    # -- running --------------------------------------------------------------------------------
    def run(self, samples: int | Sequence[int], only: Callable[[Target], bool] = lambda t: True,
            progress: Callable[[Row], None] | None = None) -> Report:
        """Fuzzes every target `only` accepts with samples 0…samples-1 (or the sample indices given)."""
        indices = range(samples) if isinstance(samples, int) else samples
        first = before = self._processes()
        rows = []
        for target in self.targets:
            if not only(target):
                continue
            row, before = self._fuzz(target, indices, before)
            rows.append(row)
            if progress:
                progress(row)
        return Report(self.seed, rows, self._final(first, [r.target for r in rows]))

    def _processes(self) -> dict[str, tuple[int | None, int, str]]:
        return {r["id"]: (r["pid"], r["restarts"], r["state"]) for r in self.app.status()["modules"]}

    def _fuzz(self, target: Target, indices: Sequence[int], before: dict[str, tuple[int | None, int, str]]
              ) -> tuple[Row, dict[str, tuple[int | None, int, str]]]:
        """Fuzzes one key; returns its row and the modules' processes after it (`before` the next key)."""
        row, start = Row(target), time.monotonic()
        sent: list[tuple[float, Sample]] = []
        if target.kind == "sub":
            faked = {p for p in self.parts if target.key == keys.hw_state(self.prefix, p)}
            self.watch.spoofed |= faked
            for i in indices:
                s = self.sample(target.key, i)
                sent.append((time.monotonic(), s))
                self.node.session.put(target.key, s.payload, encoding=s.encoding, attachment=s.attachment)
                row.samples += 1
                time.sleep(0.0005)   # paced, so a violation has few suspects
            time.sleep(0.3)          # what the samples set off has time to show
        else:
            self._query_all(target, indices, row, sent)
            time.sleep(0.1)
        suspects: dict[str, tuple[int, list[Sample]]] = {}      # kind of failure → (its row index, suspects)
        self._attribute(target, row, sent, self.watch.since(start), suspects)
        if target.kind == "sub":
            again = time.monotonic()
            resent = self._pinpoint(target, row, suspects)
            self._attribute(target, row, resent, [p for p in self.watch.since(again) if _kind(p[1]) not in suspects],
                            suspects)
            self.watch.spoofed -= faked
        try:
            now = self._processes()
        except RpcError as exc:       # the supervisor itself not answering is a finding too
            now = before
            row.fail(f"the supervisor's status did not answer: {exc}", None)
        for module, (_, restarts, state) in now.items():
            if restarts > before.get(module, (None, restarts, state))[1]:
                row.fail(f"module {module} was restarted by the supervisor ({restarts} restarts so far)",
                         sent[-1][1] if sent else None)
            elif state != "running" and before.get(module, (None, 0, "running"))[2] == "running":
                row.fail(f"module {module} is {state}", sent[-1][1] if sent else None)
        for key in self.watch.silent(time.monotonic() - STREAM_SILENCE / 4):
            row.fail(f"state stream {key} stopped", sent[-1][1] if sent else None)
        if target.kind != "sub" and (problem := self._answers(target)):
            row.fail(problem, sent[-1][1] if sent else None)
        if problem := self._calm():
            row.fail(problem, sent[-1][1] if sent else None)
        row.seconds = time.monotonic() - start
        return row, now

    @staticmethod
    def _attribute(target: Target, row: Row, sent: list[tuple[float, Sample]], problems: list[tuple[float, str]],
                   suspects: dict[str, tuple[int, list[Sample]]]) -> None:
        """Adds what the watch saw to the row, each put down to the last sample sent before it that the
        key's module could take; notes each kind's suspects (those taken just before) for `_pinpoint`."""
        for t, text in problems:
            before_it = [s for ts, s in sent if ts <= t]
            near = [s for ts, s in sent if t - SUSPECTS <= ts <= t]
            if target.cls is not None and target.kind == "sub":    # only what its subscriber took can act
                before_it = [s for s in before_it if _accepted(s, target.cls)] or before_it
                near = [s for s in near if _accepted(s, target.cls)]
            suspects.setdefault(_kind(text), (len(row.failures), near[-8:]))
            others = ", ".join(f"#{s.index}" for s in near[-9:-1])
            row.fail(text, before_it[-1] if before_it else None, f" (or one of {others})" if others else "")

    def _pinpoint(self, target: Target, row: Row, suspects: dict[str, tuple[int, list[Sample]]]
                  ) -> list[tuple[float, Sample]]:
        """Sends each suspect of each kind of failure again alone, and puts the failure down to the one
        that sets it off: a module reading only the newest sample makes the last one sent before a
        failure a poor guess. Crashes are not replayed (the restart budget is not the fuzzer's to
        spend); a replay that sets off a new kind of failure is returned with what was sent, for
        `_attribute`."""
        resent: list[tuple[float, Sample]] = []
        for kind, (index, candidates) in list(suspects.items())[:4]:
            if "left the bus" in kind:
                continue
            for sample in reversed(candidates):
                t = time.monotonic()
                resent.append((t, sample))
                for _ in range(100):     # the module reads the newest sample: send it until one is taken
                    self.node.session.put(target.key, sample.payload, encoding=sample.encoding,
                                          attachment=sample.attachment)
                    time.sleep(0.002)
                time.sleep(0.1)
                if any(_kind(text) == kind for _, text in self.watch.since(t)):
                    row.failures[index] = Failure(row.failures[index].text, sample, " (sets it off alone)")
                    break
        return resent

    def _query_all(self, target: Target, indices: Sequence[int], row: Row, sent: list[tuple[float, Sample]]) -> None:
        """Sends the samples as queries, `in_flight` at a time; stops early once the key stops answering."""
        lock = threading.Lock()
        silent = [0]
        wait = ANSWER_WITHIN * self.in_flight + 3.0      # the key's worker answers the queries one at a time

        def one(i: int) -> None:
            if silent[0] >= 3:
                return
            s = self.sample(target.key, i)
            with lock:
                sent.append((time.monotonic(), s))
                row.samples += 1
            answer = self._ask(target.key, s, timeout=wait)
            with lock:
                if answer is None:
                    silent[0] += 1
                    row.fail(f"no answer within {wait:g} s", s)
                    return
                silent[0] = 0
                row.answered += 1
                if "internal error" in answer:
                    row.fail(f"answered {answer[:120]!r}", s)

        with ThreadPoolExecutor(self.in_flight) as pool:
            list(pool.map(one, indices))
        sent.sort(key=lambda e: e[0])

    def _ask(self, key: str, s: Sample, timeout: float) -> str | None:
        """The reply's error text ('' when ok), or None when nothing answered."""
        kw: dict[str, Any] = {"payload": s.payload, "timeout": timeout}
        if s.encoding is not None:
            kw["encoding"] = s.encoding
        if s.attachment is not None:
            kw["attachment"] = s.attachment
        for reply in self.node.session.get(key, **kw):
            if reply.ok is None:
                return reply.err.payload.to_string() or "(empty error)"
            try:
                value = msgspec.msgpack.decode(reply.ok.payload.to_bytes())
            except msgspec.DecodeError:
                return ""
            return str(value.get("error", "")) if isinstance(value, dict) else ""
        return None

    def _answers(self, target: Target) -> str | None:
        """None when the key answers at once: `help` on a word key, a refusal of garbage on a typed one."""
        if target.kind == "words":
            s = Sample(target.key, -1, "help", msgspec.msgpack.encode({"words": ["help"]}), encoding_of(RpcRequest))
        else:
            s = Sample(target.key, -1, "garbage", b"\xc1", encoding_of(target.cls) if target.cls else None)
        t = time.monotonic()
        if self._ask(target.key, s, timeout=ANSWER_WITHIN) is None:
            return f"{s.what} not answered within {ANSWER_WITHIN:g} s after the fuzzing"
        took = time.monotonic() - t
        return None if took <= ANSWER_WITHIN else f"{s.what} answered after {took:.1f} s"

    def _calm(self) -> str | None:
        """Stops and holds every part between keys, so what one key set going is not put down to the
        next; resets the emergency stop if a sample engaged it, and says so if it stays engaged."""
        latched = None
        if any(t.key == keys.estop(self.prefix) for t in self.targets):
            release = estop.EStop(engaged=False, reason="fuzzer: between keys", source=FUZZER, stamp=time.time())
            self.node.session.put(keys.estop(self.prefix), encode(release), encoding=encoding_of(estop.EStop))
            time.sleep(0.05)
            if engaged := {p: s for p, s in estop.states(self.node, self.prefix).items() if s.engaged}:
                latched = f"the estop stays engaged after a reset: {engaged}"
        for part, arm in self.parts.items():
            for key, words in ((keys.cartesian_rpc(self.prefix, part), ["stop"]),
                               (keys.part_rpc(self.prefix, part), ["set", "stos"]),
                               (keys.part_rpc(self.prefix, part), ["set", "icmd", "cmds", ["pos"] * arm.dof])):
                if any(t.key == key for t in self.targets):
                    self._ask(key, Sample(key, -1, "calm", msgspec.msgpack.encode({"words": words}),
                                          encoding_of(RpcRequest)), timeout=ANSWER_WITHIN)
        return latched

    def _final(self, before: dict[str, tuple[int | None, int, str]], fuzzed: list[Target]) -> list[str]:
        """After the whole run: every module alive with its pid, every key answering, every stream on."""
        out = []
        live = self.node.live_modules(timeout=2.0)
        for module, info in self.modules.items():
            if module not in live:
                out.append(f"module {module} is gone")
            elif live[module]["pid"] != info["pid"]:
                out.append(f"module {module} runs as pid {live[module]['pid']}, was {info['pid']}")
        try:
            rows = {r["id"]: r for r in self.app.status()["modules"]}
            out += [f"module {m} restarted {rows[m]['restarts'] - r} times" for m, (_, r, _) in before.items()
                    if m in rows and rows[m]["restarts"] != r]
            out += [f"module {m} is {rows[m]['state']}" for m in before if m in rows and rows[m]["state"] != "running"]
        except RpcError as exc:
            out.append(f"the supervisor's status did not answer: {exc}")
        for t in fuzzed:
            if t.kind != "sub" and (problem := self._answers(t)):
                out.append(f"{t.key}: {problem}")
        out += [f"state stream {k} stopped" for k in self.watch.silent(time.monotonic() - STREAM_SILENCE / 4)]
        return out

    def close(self) -> None:
        self.watch.close()
