"""A module's presence on the bus: one session, its publishers, subscribers and RPC servers.

This is where the measured Zenoh gotchas are absorbed once (../ZENOH.md §1.3): the session is
closed explicitly (callback threads otherwise hang the exit), tokens are held on the object,
queries are served from worker threads and never from Zenoh callbacks, `matching_status` is read
through `.matching`, state streams use ring buffers and late joiners get the last sample.
"""
from __future__ import annotations

import logging
import os
import socket
import threading
import time
from itertools import count
from typing import Any, Callable, Generic, Iterator, TypeVar

import msgspec
import zenoh
import zenoh.ext as zext

from shared.bus import codec
from shared.bus.codec import DecodeError, Header, decode, encode, encoding_of, pack_header, schema_of
from shared.bus.keys import alive_key, meta_key, validate_chunk, validate_key
from shared.bus.messages import RpcReply, RpcRequest
from shared.bus.rpc import NoAnswer, RpcError, Vocabulary
from shared.bus.settings import BusSettings, open_session
from shared.bus.words import parse_words

T = TypeVar("T", bound=msgspec.Struct)
R = TypeVar("R", bound=msgspec.Struct)
_TEXT_ENCODINGS = ("text/plain", "zenoh/string")
_REPLY_ENCODING = zenoh.Encoding(encoding_of(RpcReply))
META_VERSION = 2
"""The `@meta/<name>` reply's format: 2 added `meta` and `schemas` (kind → key → schema)."""


class Received(Generic[T]):
    """A sample read from a subscriber: its key, its message and its header, decoded on first use
    (most readers never look at it, and every µs after a wake-up shows in round-trip latency)."""

    __slots__ = ("key", "msg", "_attachment")

    def __init__(self, key: str, msg: T, attachment: zenoh.ZBytes | None) -> None:
        self.key, self.msg, self._attachment = key, msg, attachment

    @property
    def header(self) -> Header | None:
        return Header.unpack(self._attachment.to_bytes() if self._attachment is not None else None)


class BurstLog:
    """Logs the first of a burst of similar problems and how many followed, at most once a second."""

    def __init__(self, log: logging.Logger, period: float = 1.0) -> None:
        self._log, self._period, self._last, self._suppressed = log, period, 0.0, 0

    def __call__(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last >= self._period:
            more = f" (+{self._suppressed} similar)" if self._suppressed else ""
            self._log.warning("%s%s", text, more)
            self._last, self._suppressed = now, 0
        else:
            self._suppressed += 1


class Publisher(Generic[T]):
    """Typed publisher; `latched` keeps the last sample for subscribers that join later.

    Samples go out `express` (unbatched) by default: robot state and commands are small and late
    is worse than chatty; bulk streams may pass express=False to let Zenoh batch. A congested link
    drops samples (a newer state replaces them) unless the publisher is `lossless`: then `put`
    waits, as replaying a recording must (a player under load lost 3 of 720 samples otherwise).
    """

    def __init__(self, node: "Node", key: str, cls: type[T], latched: bool = True,
                 express: bool = True, lossless: bool = False) -> None:
        self.key, self.cls, self._source = key, cls, node.name
        encoding = zenoh.Encoding(encoding_of(cls))
        congestion = zenoh.CongestionControl.BLOCK if lossless else zenoh.CongestionControl.DROP
        if latched:
            self._pub = zext.declare_advanced_publisher(
                node.session, key, encoding=encoding, express=express, congestion_control=congestion,
                cache=zext.CacheConfig(max_samples=1), publisher_detection=True)
        else:
            self._pub = node.session.declare_publisher(key, encoding=encoding, express=express,
                                                       congestion_control=congestion)
        self._seq = count()

    def put(self, msg: T) -> None:
        if type(msg) is not self.cls:
            raise TypeError(f"{self.key} carries {self.cls.__name__}, not {type(msg).__name__}")
        self._pub.put(encode(msg), attachment=pack_header(next(self._seq), self._source))

    @property
    def matching(self) -> bool:
        """True when at least one subscriber is there (gotcha: the status object is always truthy)."""
        return bool(self._pub.matching_status.matching)

    def wait_matching(self, timeout: float) -> bool:
        return _wait_matching(self._pub, timeout)


def _wait_matching(entity: Any, timeout: float) -> bool:
    """Waits until a publisher or querier has a counterpart; a fresh session learns of remote
    declarations a few ms after it opens, so the first call must not be sent into the void."""
    deadline = time.monotonic() + timeout
    while not entity.matching_status.matching:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.002)
    return True


class Subscriber(Generic[T]):
    """Typed subscriber: a ring buffer read with `recv(timeout)` / `next()` / iteration / `latest()`,
    or, with `on_message`, a callback.

    The ring buffer is Zenoh's own (RingChannel: a slow reader loses the oldest samples, never
    blocks the network thread) and samples are decoded in the reader's thread, so receiving costs
    no Python thread hop. A callback runs on the Python thread zenoh-python keeps for this
    subscriber (the network thread hands samples over and never waits for Python), in order; it
    may publish (as zenoh's z_pong does) but must not block. Samples that do not decode as `cls`
    are counted in `errors`, logged once per burst and dropped.

    Because decoding happens when a sample is read, `received` and `errors` count what has been
    read (or handed to the callback), not what is waiting in the ring buffer.
    """

    def __init__(self, node: "Node", key: str, cls: type[T], depth: int = 8,
                 on_message: Callable[[T], None] | None = None, latched: bool = True) -> None:
        self.key, self.cls = key, cls
        self.errors = 0
        self.received = 0
        self._encoding = encoding_of(cls)
        self._last: T | None = None
        self._warn = BurstLog(node.log)
        self._on_message = on_message
        handler: Any = self._on_sample if on_message else zenoh.handlers.RingChannel(depth)
        if latched:
            self._sub = zext.declare_advanced_subscriber(
                node.session, key, handler,
                history=zext.HistoryConfig(detect_late_publishers=True, max_samples=1))
        else:
            self._sub = node.session.declare_subscriber(key, handler)
        self._channel = None if on_message else self._sub.handler

    def _message(self, sample: zenoh.Sample) -> T | None:
        """The sample's message, or None (counted, logged) when it is not a valid `cls`."""
        try:
            msg = decode(sample.payload.to_bytes(), self.cls, str(sample.encoding))
        except DecodeError as exc:
            self.errors += 1
            self._warn(f"dropped a bad sample on {sample.key_expr}: {exc} [{self.errors} rejected so far]")
            return None
        self.received += 1
        self._last = msg
        return msg

    def _on_sample(self, sample: zenoh.Sample) -> None:
        msg = self._message(sample)
        if msg is not None:
            try:
                self._on_message(msg)   # type: ignore[misc]
            except Exception:  # a bad callback must not kill the stream
                logging.getLogger(__name__).exception("callback on %s failed", self.key)

    def latest(self) -> T | None:
        """The newest message so far; for a ring-buffer subscriber it consumes what is pending."""
        if self._channel is not None:
            while self.next(timeout=0) is not None:
                pass
        return self._last

    def next(self, timeout: float | None = None) -> Received[T] | None:
        """The oldest unread sample with its key and header; None after `timeout` s or on close."""
        if self._channel is None:
            raise TypeError(f"{self.key}: a callback subscriber has no buffer to read")
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            try:
                sample = self._channel.recv() if deadline is None else self._channel.try_recv()
            except zenoh.ZError:              # the session closed
                return None
            if sample is not None:
                if (msg := self._message(sample)) is not None:
                    return Received(str(sample.key_expr), msg, sample.attachment)
            elif deadline is not None:
                if time.monotonic() >= deadline:
                    return None
                time.sleep(0.0005)            # recv() has no timeout in zenoh-python

    def recv(self, timeout: float | None = None) -> T | None:
        item = self.next(timeout)
        return item.msg if item else None

    def __iter__(self) -> Iterator[T]:
        while (item := self.next()) is not None:
            yield item.msg


class RpcClient:
    """Word RPC to one key (`teo/leftArm/rpc`), with a timeout and a clear error if nobody answers."""

    def __init__(self, node: "Node", key: str, timeout: float = 2.0) -> None:
        self.key, self.timeout = key, timeout
        self._querier = node.session.declare_querier(key, timeout=timeout)
        self._encoding = zenoh.Encoding(encoding_of(RpcRequest))

    def ask(self, *words: Any) -> RpcReply:
        """The whole reply, failures included; raises RpcError only when no one answers."""
        payload = encode(RpcRequest(list(words)))
        if not _wait_matching(self._querier, self.timeout):
            raise NoAnswer(f"no module answers on {self.key} within {self.timeout:g} s")
        for reply in self._querier.get(payload=payload, encoding=self._encoding):
            if (ok := reply.ok) is None:
                raise RpcError(f"{self.key}: {reply.err.payload.to_string()}")
            try:
                return decode(ok.payload.to_bytes(), RpcReply, str(ok.encoding), where=self.key)
            except DecodeError as exc:
                raise RpcError(f"{self.key}: malformed reply: {exc}") from None
        raise NoAnswer(f"no module answers on {self.key} within {self.timeout:g} s")

    def call(self, *words: Any) -> Any:
        """The reply's value; raises RpcError with the module's message on `[fail]`."""
        reply = self.ask(*words)
        if not reply.ok:
            raise RpcError(reply.error)
        return reply.value

    def call_text(self, text: str) -> Any:
        return self.call(*parse_words(text))


class Node:
    """One module's session: presence token `@alive/<name>`, a `@meta/<name>` description of its
    keys, and the factories for publishers, subscribers and RPC."""

    def __init__(self, name: str, settings: BusSettings | None = None, *, presence: bool = True) -> None:
        self.name = validate_chunk(name, "module name")
        self.settings = settings or BusSettings.from_env()
        self.log = logging.getLogger(name)
        self.session = open_session(self.settings)
        self.keys: dict[str, dict[str, str]] = {"pub": {}, "sub": {}, "rpc": {}}   # kind → key → schema
        self._closers: list[Callable[[], None]] = []
        self._workers: list[threading.Thread] = []
        self._queriers: dict[tuple[str, float], zenoh.Querier] = {}
        self._busy = threading.Condition()   # counts queries being answered, so close() lets them finish
        self._inflight = 0
        self._closed = False
        self._started = time.time()
        self._token: zenoh.LivelinessToken | None = None
        if presence:
            self.announce()

    # -- streams -------------------------------------------------------------------------------
    def publisher(self, key: str, cls: type[T], latched: bool = True, express: bool = True,
                  lossless: bool = False) -> Publisher[T]:
        self.keys["pub"][validate_key(key)] = schema_of(cls)
        return Publisher(self, key, cls, latched, express, lossless)

    def subscriber(self, key: str, cls: type[T], depth: int = 8,
                   on_message: Callable[[T], None] | None = None, latched: bool = True) -> Subscriber[T]:
        self.keys["sub"][validate_key(key)] = schema_of(cls)
        return Subscriber(self, key, cls, depth, on_message, latched)

    def raw_subscriber(self, key: str, callback: Callable[[zenoh.Sample], None]) -> zenoh.Subscriber:
        """Samples of any schema, undecoded (what a recorder takes); `@meta` lists the key with schema `*`."""
        self.keys["sub"][validate_key(key)] = "*"
        return self.session.declare_subscriber(key, callback)

    # -- RPC -----------------------------------------------------------------------------------
    def serve(self, key: str, vocabulary: Vocabulary) -> None:
        """Answers word commands on `key` from `vocabulary` (msgpack RpcRequest, or plain text)."""
        self.keys["rpc"][validate_key(key)] = schema_of(RpcRequest)
        warn = BurstLog(self.log)

        def handle(query: zenoh.Query) -> None:
            try:
                payload = query.payload.to_bytes() if query.payload is not None else b""
                words = self._request_words(key, payload, query.encoding)
                reply = RpcReply(ok=True, value=codec.plain(vocabulary.dispatch(words, len(payload))))
            except DecodeError as exc:
                warn(f"bad request on {exc}")
                reply = RpcReply(ok=False, error=str(exc))
            except RpcError as exc:
                reply = RpcReply(ok=False, error=str(exc))
            except Exception as exc:  # a handler bug answers [fail] and the module keeps serving
                self.log.exception("%s: command failed", key)
                reply = RpcReply(ok=False, error=f"internal error: {type(exc).__name__}: {exc}")
            query.reply(key, encode(reply), encoding=_REPLY_ENCODING)

        self._serve_raw(key, handle)

    @staticmethod
    def _request_words(key: str, payload: bytes, encoding: zenoh.Encoding | None) -> list[Any]:
        encoding = str(encoding) if encoding is not None else ""
        if encoding.startswith(_TEXT_ENCODINGS):
            return parse_words(payload.decode("utf-8", "replace"))
        return decode(payload, RpcRequest, where=key).words

    def serve_typed(self, key: str, request_cls: type[T], handler: Callable[[T], msgspec.Struct]) -> None:
        """Answers typed requests (e.g. a rollout batch) with a typed reply; errors become reply_err."""
        self.keys["rpc"][validate_key(key)] = schema_of(request_cls)

        def handle(query: zenoh.Query) -> None:
            try:
                request = decode(query.payload.to_bytes() if query.payload is not None else b"",
                                 request_cls, where=key)
                result = handler(request)
                query.reply(key, encode(result), encoding=encoding_of(type(result)))
            except (RpcError, DecodeError, ValueError) as exc:
                query.reply_err(str(exc))
            except Exception as exc:
                self.log.exception("%s: request failed", key)
                query.reply_err(f"internal error: {type(exc).__name__}: {exc}")

        self._serve_raw(key, handle)

    def client(self, key: str, timeout: float = 2.0) -> RpcClient:
        return RpcClient(self, validate_key(key), timeout)

    def request(self, key: str, msg: msgspec.Struct, reply_cls: type[R], timeout: float = 10.0) -> R:
        """One typed request to whoever serves `key`; raises RpcError on an error or no answer.
        It blocks in Zenoh with the GIL released, so threads can keep several servers busy."""
        querier = self._queriers.get((key, timeout))
        if querier is None:
            querier = self._queriers[(key, timeout)] = self.session.declare_querier(key, timeout=timeout)
        if not _wait_matching(querier, timeout):
            raise NoAnswer(f"no module answers on {key} within {timeout:g} s")
        for reply in querier.get(payload=encode(msg), encoding=encoding_of(type(msg))):
            if (ok := reply.ok) is None:
                raise RpcError(f"{key}: {reply.err.payload.to_string()}")
            try:
                return decode(ok.payload.to_bytes(), reply_cls, str(ok.encoding), where=key)
            except DecodeError as exc:
                raise RpcError(f"{key}: malformed reply: {exc}") from None
        raise NoAnswer(f"no module answers on {key} within {timeout:g} s")

    def _serve_raw(self, key: str, handle: Callable[[zenoh.Query], None]) -> None:
        queryable = self.session.declare_queryable(key, zenoh.handlers.FifoChannel(256))

        def worker() -> None:
            while True:
                try:
                    query = queryable.recv()
                except zenoh.ZError:      # the session closed: this worker's life is over
                    return
                with self._busy:
                    self._inflight += 1
                try:
                    with query:
                        handle(query)
                finally:
                    with self._busy:
                        self._inflight -= 1
                        self._busy.notify_all()

        thread = threading.Thread(target=worker, name=f"rpc:{key}", daemon=True)
        thread.start()
        self._workers.append(thread)

    # -- presence ------------------------------------------------------------------------------
    def announce(self) -> None:
        """Declares this module alive (token held on the object) and serves its description."""
        if self._token is None:
            self._serve_raw(meta_key(self.name), self._reply_meta)
            self._token = self.session.liveliness().declare_token(alive_key(self.name))

    def _reply_meta(self, query: zenoh.Query) -> None:
        info = {"name": self.name, "pid": os.getpid(), "host": socket.gethostname(),
                "started": self._started, "meta": META_VERSION, "keys": {k: sorted(v) for k, v in self.keys.items()},
                "schemas": {k: dict(sorted(v.items())) for k, v in self.keys.items()}}
        query.reply(meta_key(self.name), codec.pack(info), encoding="application/msgpack")

    def live_modules(self, timeout: float = 1.0) -> dict[str, dict[str, Any]]:
        """Live modules with what each declares (pid, host, keys), from their `@meta` replies.

        A liveliness *get* from a young session was seen to miss tokens the router knew, while a
        query to the modules' own queryables was complete, so the snapshot asks the modules.
        """
        found: dict[str, dict[str, Any]] = {}
        for r in self.session.get("@meta/*", timeout=timeout):
            if r.ok:
                info = msgspec.msgpack.decode(r.ok.payload.to_bytes())
                found[info["name"]] = info
        return found

    def watch_presence(self) -> "Presence":
        return Presence(self)

    # -- life ----------------------------------------------------------------------------------
    def _on_close(self, fn: Callable[[], None]) -> None:
        self._closers.append(fn)

    def close(self) -> None:
        """Undeclares everything; safe to call twice and from a signal handler's thread."""
        if self._closed:
            return
        self._closed = True
        with self._busy:                     # e.g. the reply to `quit` is still on its way out
            self._busy.wait_for(lambda: self._inflight == 0, timeout=1.0)
        for fn in self._closers:
            fn()
        self._token = None
        self.session.close()
        for thread in self._workers:   # out of Rust before the interpreter ends: a daemon thread
            if thread is not threading.current_thread():   # still inside recv() at exit aborts
                thread.join(timeout=1.0)                    # the process (SIGABRT)

    def __enter__(self) -> "Node":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Presence:
    """Live module names, kept current by a liveliness subscriber (history: tokens already there)."""

    def __init__(self, node: Node) -> None:
        self.alive: set[str] = set()
        self._changed = threading.Condition()
        node.session.liveliness().declare_subscriber("@alive/*", self._on_token, history=True)
        node._on_close(self._wake)

    def _on_token(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._changed:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(name)
            else:
                self.alive.discard(name)
            self._changed.notify_all()

    def _wake(self) -> None:
        with self._changed:
            self._changed.notify_all()

    def wait(self, predicate: Callable[[set[str]], bool], timeout: float) -> bool:
        """Waits until `predicate(alive)` holds; False after `timeout` seconds."""
        with self._changed:
            return self._changed.wait_for(lambda: predicate(self.alive), timeout)
