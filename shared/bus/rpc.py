"""Word vocabularies: the `respond()` of a YARP module, declared as data so `help` and the
console's completion come from the same table that dispatches.

Each command is declared once with what it is (`Vocabulary.add`): read-only or commanding (what
an access policy grants viewers and operators), how long it may take before a client gives up
(long-running commands such as `wait` declare their own timeout), and the largest request it
takes. `help` replies every declaration, so a client can tell all of this without a guess.
The server enforces the same declaration: a request above its command's limit is refused before
it is parsed, and one that waited in the queue beyond its command's timeout is not run (its client
has given up); commands declared longer than `DEFAULT_TIMEOUT` run on their own threads.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any, Callable, Literal

from shared.bus.words import MAX_DEPTH, measure

DEFAULT_TIMEOUT = 2.0
"""Seconds a client waits for an ordinary command's reply."""
MAX_REQUEST_BYTES = 64 * 1024
"""The largest request an ordinary command takes; a command taking more declares it."""
MAX_WORDS = 4096
"""The most words a request may carry, nested ones included: no command takes more, and parsing
more would hold the key's worker for nothing."""


class RpcError(RuntimeError):
    """A command that failed; its text is the `[fail]` reply the caller sees."""


class NoAnswer(RpcError):
    """Nobody serves the key, or nobody answered in time: worth retrying elsewhere, unlike a refusal."""


Access = Literal["read", "command"]


@dataclass(frozen=True)
class Command:
    """One declared command: its words, handler and what it is."""
    words: tuple[str, ...]
    handler: Callable[..., Any]
    help: str
    args: str
    access: Access      # read: changes nothing (viewers may); command: moves, changes or stops something
    timeout: float      # seconds a client should wait for the reply
    max_bytes: int      # the largest request, in bytes, it takes
    fewest: int         # positional arguments the handler needs …
    most: float         # … and takes (inf with *args); read once, as binding per call cost 3–8 µs

    def usage(self) -> str:
        return " ".join(self.words + ((self.args,) if self.args else ()))

    def declaration(self) -> dict[str, Any]:
        return {"access": self.access, "timeout": self.timeout, "max_bytes": self.max_bytes}


def _arity(words: str, handler: Callable[..., Any]) -> tuple[int, float]:
    """How many words a handler takes after its command; keyword-only needs cannot come from words."""
    fewest, most = 0, 0.0
    for p in inspect.signature(handler).parameters.values():
        if p.kind is p.VAR_POSITIONAL:
            most = float("inf")
        elif p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD):
            most += 1
            fewest += p.default is p.empty
        elif p.kind is p.KEYWORD_ONLY and p.default is p.empty:
            raise ValueError(f"command {words!r}: handler needs keyword-only {p.name!r}, which words cannot give")
    return fewest, most


class Vocabulary:
    """Maps leading words (`get encs`, `set pos`) to handlers; the longest match wins.

    Every vocabulary answers `help` and `status` (from `status`), so every RPC server does.
    """

    def __init__(self, status: Callable[[], dict[str, Any]]) -> None:
        self._commands: dict[tuple[str, ...], Command] = {}
        self._longest = 0
        self.add("help", self.help, help="this list, with each command's access, timeout and request limit",
                 read=True)
        self.add("status", status, help="state and counters", read=True)

    def add(self, words: str, handler: Callable[..., Any], help: str = "", args: str = "", *,
            read: bool = False, timeout: float = DEFAULT_TIMEOUT, max_bytes: int = MAX_REQUEST_BYTES) -> None:
        """Declares a command: `read` when it changes nothing; `timeout` for one that takes long."""
        key = tuple(words.split())
        if not key or key in self._commands:
            raise ValueError(f"command {words!r} is empty or declared twice")
        if not timeout > 0 or max_bytes < 1:
            raise ValueError(f"command {words!r}: timeout and max_bytes must be positive")
        self._commands[key] = Command(key, handler, help, args, "read" if read else "command", float(timeout),
                                      int(max_bytes), *_arity(words, handler))
        self._longest = max(self._longest, len(key))

    def commands(self) -> list[Command]:
        return sorted(self._commands.values(), key=lambda c: c.words)

    def help(self) -> list[list[Any]]:
        """[[usage, help, declaration], …]: what `help` replies and the console completes from."""
        return [[c.usage(), c.help, c.declaration()] for c in self.commands()]

    def find(self, words: list[Any]) -> tuple[Command, list[Any]]:
        """The command the words name and its arguments."""
        if not words:
            raise RpcError("empty command; try 'help'")
        head = [str(w) for w in words[:self._longest]]
        for n in range(len(head), 0, -1):
            cmd = self._commands.get(tuple(head[:n]))
            if cmd is not None:
                return cmd, words[n:]
        raise RpcError(f"unknown command {' '.join(head[:2])!r}; try 'help'")

    @property
    def max_bytes(self) -> int:
        """The largest request any command takes: what may be read before the command is known."""
        return max(c.max_bytes for c in self._commands.values())

    def check_size(self, head: list[str], size: int) -> None:
        """Refuses a request of `size` bytes before it is parsed: against the limit of the command its
        leading words name, or the largest limit when they name none (yet)."""
        cmd = next((c for n in range(min(len(head), self._longest), 0, -1)
                    if (c := self._commands.get(tuple(head[:n]))) is not None), None)
        limit, what = (cmd.max_bytes, cmd.usage()) if cmd is not None else (self.max_bytes, "every command")
        if size > limit:
            raise RpcError(f"{what}: a request of {size} bytes exceeds the {limit}-byte limit")

    def prepare(self, words: list[Any], size: int = 0) -> tuple[Command, list[Any]]:
        """The command the words name and its arguments, checked against its declaration: `size`
        (the request's bytes) against its limit, the number of words, the handler's arity."""
        cmd, args = self.find(words)
        if size > cmd.max_bytes:
            raise RpcError(f"{cmd.usage()}: a request of {size} bytes exceeds its {cmd.max_bytes}-byte limit")
        count, depth = measure(words)
        if count > MAX_WORDS or depth > MAX_DEPTH:
            raise RpcError(f"{cmd.usage()}: a request of {count} words nested {depth} deep exceeds the limits "
                           f"({MAX_WORDS} words, {MAX_DEPTH} deep)")
        if not cmd.fewest <= len(args) <= cmd.most:
            raise RpcError(f"usage: {cmd.usage()}")
        return cmd, args

    def dispatch(self, words: list[Any], size: int = 0) -> Any:
        """Runs the command the words name (checked as `prepare` does)."""
        cmd, args = self.prepare(words, size)
        return cmd.handler(*args)
