"""YARP bottle text: `set poss (10 20 -5.5)` ⇄ ["set", "poss", [10, 20, -5.5]].

Commands stay words, as in `yarp rpc`, so that the console, scripts and the wire agree.
"""
from __future__ import annotations

import shlex
from typing import Any


class WordsError(ValueError):
    pass


def _atom(token: str) -> Any:
    for convert in (int, float):
        try:
            return convert(token)
        except ValueError:
            pass
    return token


def parse_words(text: str) -> list[Any]:
    """Splits a command line into words; numbers become numbers, `( … )` a nested list."""
    lexer = shlex.shlex(text.replace("(", " ( ").replace(")", " ) "), posix=True)
    lexer.whitespace_split = True
    lexer.commenters = ""
    stack: list[list[Any]] = [[]]
    try:
        tokens = list(lexer)
    except ValueError as exc:
        raise WordsError(f"cannot parse {text!r}: {exc}") from None
    for token in tokens:
        if token == "(":
            stack.append([])
        elif token == ")":
            if len(stack) == 1:
                raise WordsError(f"unbalanced ')' in {text!r}")
            inner = stack.pop()
            stack[-1].append(inner)
        else:
            stack[-1].append(_atom(token))
    if len(stack) != 1:
        raise WordsError(f"unbalanced '(' in {text!r}")
    return stack[0]


def format_words(value: Any) -> str:
    """The inverse of parse_words, for printing replies the YARP way."""
    if isinstance(value, (list, tuple)):
        return "(" + " ".join(format_words(v) for v in value) + ")"
    if isinstance(value, dict):
        return "(" + " ".join(f"({k} {format_words(v)})" for k, v in value.items()) + ")"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, str) and (not value or any(c in value for c in " ()\"")):
        return '"' + value.replace('"', '\\"') + '"'
    return str(value)
