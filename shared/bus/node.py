"""A module's presence on the bus: one session, its publishers, subscribers and RPC servers.

This is where the measured Zenoh gotchas are absorbed once (../ZENOH.md §1.3): the session is
closed explicitly (callback threads otherwise hang the exit), tokens are held on the object,
queries are served from worker threads and never from Zenoh callbacks, `matching_status` is read
through `.matching`, state streams use ring buffers and late joiners get the last sample.
"""
from __future__ import annotations

import inspect
import logging
import os
import queue
import socket
import threading
import time
import weakref
from contextlib import contextmanager
from itertools import count
from typing import Any, Callable, Generic, Iterator, TypeVar

import msgspec
import zenoh
import zenoh.ext as zext

from shared.bus import codec
from shared.bus.codec import DecodeError, Header, decode, encode, encoding_of, pack_header, schema_of
from shared.bus.keys import alive_key, meta_key, validate_chunk, validate_key
from shared.bus.messages import RpcReply, RpcRequest
from shared.bus.rpc import DEFAULT_TIMEOUT, MAX_REQUEST_BYTES, MAX_WORDS, Command, NoAnswer, RpcError, Vocabulary
from shared.bus.settings import BusSettings, open_session
from shared.bus.words import WordsError, parse_words

T = TypeVar("T", bound=msgspec.Struct)
R = TypeVar("R", bound=msgspec.Struct)
_TEXT_ENCODINGS = ("text/plain", "zenoh/string")
_REPLY_ENCODING = zenoh.Encoding(encoding_of(RpcReply))
QUEUE_DEPTH = 256
"""Queries waiting on one key; more are refused at once (a deadline answers stale ones quickly)."""
LONG_COMMANDS = 4
"""Long commands (declared longer than an ordinary one) that may run at once on one key."""
_HEAD = 256
"""Bytes of a text request read to find its command before the whole is parsed."""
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
        self.refused: dict[str, int] = {}    # served key → requests refused unrun (too large, malformed, late)
        self._closed = False
        self._started = time.time()
        self._token: zenoh.LivelinessToken | None = None
        self._presence: Presence | None = None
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
        """Answers word commands on `key` from `vocabulary` (msgpack RpcRequest, or plain text).

        Each request is held to its command's declaration before anything runs: its size before it
        is parsed, its words, its time in the queue. A command declared longer than an ordinary one
        (`wait 30`) runs on a thread of its own, so `stop` is still answered while it waits.
        """
        self.keys["rpc"][validate_key(key)] = schema_of(RpcRequest)
        warn = BurstLog(self.log)
        long_slots = threading.BoundedSemaphore(LONG_COMMANDS)

        def answer(query: zenoh.Query, reply: RpcReply) -> None:
            try:
                query.reply(key, encode(reply), encoding=_REPLY_ENCODING)
            except zenoh.ZError:                 # the session closed under a long command
                pass

        def run(cmd: Command, args: list[Any]) -> RpcReply:
            try:
                return RpcReply(ok=True, value=codec.plain(cmd.handler(*args)))
            except RpcError as exc:
                return RpcReply(ok=False, error=str(exc))
            except ValueError as exc:            # an argument the handler cannot take: the caller's error
                return RpcReply(ok=False, error=f"{cmd.usage()}: {exc}")
            except Exception as exc:  # a handler bug answers [fail] and the module keeps serving
                self.log.exception("%s: command failed", key)
                return RpcReply(ok=False, error=f"internal error: {type(exc).__name__}: {exc}")

        def run_long(query: zenoh.Query, cmd: Command, args: list[Any]) -> None:
            try:
                with self._answering(), query:
                    answer(query, run(cmd, args))
            finally:
                long_slots.release()

        def handle(query: zenoh.Query, waited: float) -> None:
            try:
                payload = query.payload.to_bytes() if query.payload is not None else b""
                cmd, args = vocabulary.prepare(self._request_words(key, vocabulary, payload, query.encoding),
                                               len(payload))
                if waited > cmd.timeout:
                    raise RpcError(f"{cmd.usage()}: not run, it waited {waited:.1f} s in the queue, "
                                   f"beyond its {cmd.timeout:g} s deadline")
                if cmd.timeout > DEFAULT_TIMEOUT and not long_slots.acquire(blocking=False):
                    raise RpcError(f"{cmd.usage()}: {LONG_COMMANDS} long commands already run on {key}")
            except (DecodeError, WordsError, RpcError) as exc:
                self.refused[key] = self.refused.get(key, 0) + 1
                warn(f"{key}: refused a request: {exc} [{self.refused[key]} refused so far]")
                with query:
                    answer(query, RpcReply(ok=False, error=str(exc)))
                return
            if cmd.timeout > DEFAULT_TIMEOUT:
                threading.Thread(target=run_long, args=(query, cmd, args), name=f"rpc:{key}:{cmd.usage()}",
                                 daemon=True).start()
                return
            with query:
                answer(query, run(cmd, args))

        self._serve_raw(key, handle)

    @staticmethod
    def _request_words(key: str, vocabulary: Vocabulary, payload: bytes,
                       encoding: zenoh.Encoding | None) -> list[Any]:
        """The request's words, refused unread when larger than its command (or any command) takes."""
        encoding = str(encoding) if encoding is not None else ""
        if encoding.startswith(_TEXT_ENCODINGS):
            vocabulary.check_size(payload[:_HEAD].decode("utf-8", "replace").split(), len(payload))
            return parse_words(payload.decode("utf-8", "replace"), max_words=MAX_WORDS)
        vocabulary.check_size([], len(payload))
        schema = encoding if encoding.startswith(f"{codec.MSGPACK};") else None   # one that names none may be words
        return decode(payload, RpcRequest, schema, where=key).words

    def serve_typed(self, key: str, request_cls: type[T], handler: Callable[[T], msgspec.Struct],
                    timeout: float | None = None) -> None:
        """Answers typed requests (e.g. a rollout batch) with a typed reply; errors become reply_err.

        A request larger than `request_cls.max_bytes` (a ClassVar; `MAX_REQUEST_BYTES` without one)
        is refused before it is decoded, and one that waited longer than `timeout` s in the queue is
        refused unrun, as its client has given up.
        """
        self.keys["rpc"][validate_key(key)] = schema_of(request_cls)
        limit: int = getattr(request_cls, "max_bytes", MAX_REQUEST_BYTES)
        warn = BurstLog(self.log)

        def handle(query: zenoh.Query, waited: float) -> None:
            with query:
                try:
                    payload = query.payload.to_bytes() if query.payload is not None else b""
                    if len(payload) > limit:
                        raise RpcError(f"{key}: a {schema_of(request_cls)} request of {len(payload)} bytes "
                                       f"exceeds its {limit}-byte limit")
                    if timeout is not None and waited > timeout:
                        raise RpcError(f"{key}: not run, the request waited {waited:.1f} s in the queue, "
                                       f"beyond its {timeout:g} s deadline")
                    request = decode(payload, request_cls, where=key)
                except (RpcError, DecodeError) as exc:
                    self.refused[key] = self.refused.get(key, 0) + 1
                    warn(f"{key}: refused a request: {exc} [{self.refused[key]} refused so far]")
                    query.reply_err(str(exc))
                    return
                try:
                    result = handler(request)
                    query.reply(key, encode(result), encoding=encoding_of(type(result)))
                except (RpcError, ValueError) as exc:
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

    @contextmanager
    def _answering(self) -> Iterator[None]:
        """Counts a query being answered, so close() lets it finish."""
        with self._busy:
            self._inflight += 1
        try:
            yield
        finally:
            with self._busy:
                self._inflight -= 1
                self._busy.notify_all()

    def _serve_raw(self, key: str, handle: Callable[[zenoh.Query, float], None]) -> None:
        """Queries on `key` answered in order by one worker thread: `handle(query, seconds it waited)`.

        A receiver thread takes each query from Zenoh as it arrives, stamps it and queues it, so a
        deadline counts the time spent waiting and a full queue is refused at once. (A Zenoh
        callback would save that thread but runs on a non-daemon thread that keeps an unclosed
        session's process from exiting.)
        """
        queryable = self.session.declare_queryable(key, zenoh.handlers.FifoChannel(QUEUE_DEPTH))
        pending: queue.SimpleQueue[tuple[zenoh.Query, float] | None] = queue.SimpleQueue()   # C: the fast one

        def receiver() -> None:
            while True:
                try:
                    query = queryable.recv()
                except zenoh.ZError:      # the session closed: so is the worker, once it is told
                    pending.put(None)
                    return
                if pending.qsize() < QUEUE_DEPTH:
                    pending.put((query, time.monotonic()))
                    continue
                with query:
                    query.reply_err(f"{key}: {QUEUE_DEPTH} requests are already waiting; try again later")

        def worker() -> None:
            while (item := pending.get()) is not None and not self._closed:
                query, t_arrived = item
                with self._answering():
                    try:
                        handle(query, time.monotonic() - t_arrived)
                    except Exception:     # a bug here must not leave the key answering nothing
                        self.log.exception("%s: a query could not be answered", key)

        for fn, role in ((receiver, "in"), (worker, "rpc")):
            thread = threading.Thread(target=fn, name=f"{role}:{key}", daemon=True)
            thread.start()
            self._workers.append(thread)

    # -- presence ------------------------------------------------------------------------------
    def announce(self) -> None:
        """Declares this module alive (token held on the object) and serves its description."""
        if self._token is None:
            self._serve_raw(meta_key(self.name), self._reply_meta)
            self._token = self.session.liveliness().declare_token(alive_key(self.name))

    def _reply_meta(self, query: zenoh.Query, waited: float) -> None:
        info = {"name": self.name, "pid": os.getpid(), "host": socket.gethostname(),
                "started": self._started, "meta": META_VERSION, "keys": {k: sorted(v) for k, v in self.keys.items()},
                "schemas": {k: dict(sorted(v.items())) for k, v in self.keys.items()}}
        with query:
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
        """The node's one view of who is alive (a liveliness subscriber shared by every caller)."""
        if self._presence is None:
            self._presence = Presence(self)
        return self._presence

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
    """Live module names, kept current by a liveliness subscriber (history: tokens already there).

    `on_leave` callbacks hear of a module whose token vanished (it closed, was killed, or its link
    was lost) the moment Zenoh does, on Zenoh's thread: they must be quick and never block. A
    bound method is held weakly, so a listener (a rollout pool) ends with its owner.
    """

    def __init__(self, node: Node) -> None:
        self.alive: set[str] = set()
        self._changed = threading.Condition()
        self._on_leave: list[Callable[[], Callable[[str], None] | None]] = []   # references to listeners
        self._log = node.log
        self._sub = node.session.liveliness().declare_subscriber("@alive/*", self._on_token, history=True)
        node._on_close(self._wake)

    def on_leave(self, callback: Callable[[str], None]) -> None:
        ref = weakref.WeakMethod(callback) if inspect.ismethod(callback) else lambda: callback
        with self._changed:
            self._on_leave.append(ref)   # type: ignore[arg-type]

    def _on_token(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        left = sample.kind != zenoh.SampleKind.PUT
        with self._changed:
            if left:
                self.alive.discard(name)
                self._on_leave = [ref for ref in self._on_leave if ref() is not None]
            else:
                self.alive.add(name)
            self._changed.notify_all()
            listeners = [ref() for ref in self._on_leave] if left else []
        for callback in listeners:
            try:
                if callback is not None:
                    callback(name)
            except Exception:      # one listener's bug must not deafen the others
                self._log.exception("presence listener failed on %s leaving", name)

    def _wake(self) -> None:
        with self._changed:
            self._changed.notify_all()

    def wait(self, predicate: Callable[[set[str]], bool], timeout: float) -> bool:
        """Waits until `predicate(alive)` holds; False after `timeout` seconds."""
        with self._changed:
            return self._changed.wait_for(lambda: predicate(self.alive), timeout)
