"""Word vocabularies: the `respond()` of a YARP module, declared as data so `help` and the
console's completion come from the same table that dispatches."""
from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any, Callable


class RpcError(RuntimeError):
    """A command that failed; its text is the `[fail]` reply the caller sees."""


@dataclass(frozen=True)
class Command:
    words: tuple[str, ...]
    handler: Callable[..., Any]
    help: str
    args: str
    signature: inspect.Signature     # read once: inspecting a handler on every call cost 8 µs

    def usage(self) -> str:
        return " ".join(self.words + ((self.args,) if self.args else ()))


class Vocabulary:
    """Maps leading words (`get encs`, `set pos`) to handlers; the longest match wins."""

    def __init__(self) -> None:
        self._commands: dict[tuple[str, ...], Command] = {}
        self._longest = 0

    def add(self, words: str, handler: Callable[..., Any], help: str = "", args: str = "") -> None:
        key = tuple(words.split())
        if not key or key in self._commands:
            raise ValueError(f"command {words!r} is empty or declared twice")
        self._commands[key] = Command(key, handler, help, args, inspect.signature(handler))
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
        try:
            cmd.signature.bind(*args)
        except TypeError:
            raise RpcError(f"usage: {cmd.usage()}") from None
        return cmd.handler(*args)
