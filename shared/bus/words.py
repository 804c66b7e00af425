"""YARP bottle text: `set poss (10 20 -5.5)` ⇄ ["set", "poss", [10, 20, -5.5]].

Commands stay words, as in `yarp rpc`, so that the console, scripts and the wire agree.
"""
from __future__ import annotations

import shlex
from typing import Any

MAX_DEPTH = 32
"""The deepest nesting of lists in a request: deeper ones only exhaust the recursion of whoever
reads, prints or packs them."""


_QUOTED = "()\"'\\"
"""Characters a word is quoted for (besides whitespace): list brackets and shlex's quotes and escape."""


class WordsError(ValueError):
    pass


def _atom(token: str) -> Any:
    for convert in (int, float):
        try:
            return convert(token)
        except ValueError:
            pass
    return token


def _excerpt(text: str, limit: int = 60) -> str:
    """The text as an error shows it: a long request is named, not echoed back whole."""
    return repr(text) if len(text) <= limit else f"{text[:limit]!r}… ({len(text)} characters)"


def parse_words(text: str, max_words: int | None = None) -> list[Any]:
    """Splits a command line into words; numbers become numbers, `( … )` a nested list (at most
    `MAX_DEPTH` deep). Past `max_words` words (a list counts as one more) it stops reading."""
    lexer = shlex.shlex(text.replace("(", " ( ").replace(")", " ) "), posix=True)
    lexer.whitespace_split = True
    lexer.commenters = ""
    stack: list[list[Any]] = [[]]
    words = 0
    try:
        for token in lexer:
            words += token != ")"
            if max_words is not None and words > max_words:
                raise WordsError(f"more than {max_words} words in {_excerpt(text)}")
            if token == "(":
                if len(stack) > MAX_DEPTH:
                    raise WordsError(f"lists nested deeper than {MAX_DEPTH} in {_excerpt(text)}")
                stack.append([])
            elif token == ")":
                if len(stack) == 1:
                    raise WordsError(f"unbalanced ')' in {_excerpt(text)}")
                inner = stack.pop()
                stack[-1].append(inner)
            else:
                stack[-1].append(_atom(token))
    except WordsError:
        raise
    except ValueError as exc:           # shlex: "No closing quotation", "No escaped character"
        raise WordsError(f"cannot parse {_excerpt(text)}: {exc}") from None
    if len(stack) != 1:
        raise WordsError(f"unbalanced '(' in {_excerpt(text)}")
    return stack[0]


def measure(words: Any) -> tuple[int, int]:
    """(words, depth) of a decoded request, a list counting as one word more than its own; read
    without recursion, as the request may be nested arbitrarily deep."""
    count, deepest, todo = 0, 0, [(words, 0)]
    while todo:
        value, depth = todo.pop()
        count += 1
        if isinstance(value, list):
            deepest = max(deepest, depth)
            todo.extend((v, depth + 1) for v in value)
    return count - 1, deepest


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
    if isinstance(value, str) and (not value or any(c in _QUOTED or c.isspace() for c in value)):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return str(value)
