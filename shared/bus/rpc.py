"""Word vocabularies: the `respond()` of a YARP module, declared as data so `help` and the
console's completion come from the same table that dispatches."""
from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any, Callable


class RpcError(RuntimeError):
    """A command that failed; its text is the `[fail]` reply the caller sees."""


class NoAnswer(RpcError):
    """Nobody serves the key, or nobody answered in time: worth retrying elsewhere, unlike a refusal."""


@dataclass(frozen=True)
class Command:
    words: tuple[str, ...]
    handler: Callable[..., Any]
    help: str
    args: str
    fewest: int        # positional arguments the handler needs …
    most: float        # … and takes (inf with *args); read once, as binding per call cost 3–8 µs

    def usage(self) -> str:
        return " ".join(self.words + ((self.args,) if self.args else ()))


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
    """Maps leading words (`get encs`, `set pos`) to handlers; the longest match wins."""

    def __init__(self) -> None:
        self._commands: dict[tuple[str, ...], Command] = {}
        self._longest = 0

    def add(self, words: str, handler: Callable[..., Any], help: str = "", args: str = "") -> None:
        key = tuple(words.split())
        if not key or key in self._commands:
            raise ValueError(f"command {words!r} is empty or declared twice")
        self._commands[key] = Command(key, handler, help, args, *_arity(words, handler))
        self._longest = max(self._longest, len(key))

    def commands(self) -> list[Command]:
        return sorted(self._commands.values(), key=lambda c: c.words)

    def help(self) -> list[list[str]]:
        """[[usage, help], …]: what `help` replies and the console completes from."""
        return [[c.usage(), c.help] for c in self.commands()]

    def dispatch(self, words: list[Any]) -> Any:
        if not words:
            raise RpcError("empty command; try 'help'")
        head = [str(w) for w in words[:self._longest]]
        for n in range(len(head), 0, -1):
            cmd = self._commands.get(tuple(head[:n]))
            if cmd is not None:
                return self._call(cmd, words[n:])
        raise RpcError(f"unknown command {' '.join(head[:2])!r}; try 'help'")

    @staticmethod
    def _call(cmd: Command, args: list[Any]) -> Any:
        if not cmd.fewest <= len(args) <= cmd.most:
            raise RpcError(f"usage: {cmd.usage()}")
        return cmd.handler(*args)
