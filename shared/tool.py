"""How the command-line tools join a running system: a client session that fails fast.

The tools are clients, not modules: they hold no presence token (so `cgda ls` does not list them),
they give up on an unreachable router after a few seconds with the endpoint named, and they end
on SIGTERM as on Ctrl-C, closing their session so no Zenoh thread keeps the process alive.
"""
from __future__ import annotations

import signal
import sys
from contextlib import contextmanager
from dataclasses import replace
from enum import IntEnum
from typing import Iterator

import typer

from shared.bus import BusSettings, Node

CONNECT_TIMEOUT = 3.0
"""Seconds a tool waits for the router before it says so and exits 2."""


class Outcome(IntEnum):
    """A command's result, which is also the exit code of a tool that ends on it."""
    OK = 0
    FAIL = 1            # the target answered [fail]
    NO_ANSWER = 2       # the router or the target cannot be reached


def client_settings(connect: str | None, namespace: str | None) -> BusSettings:
    """The CGDA_* environment, overridden by the tool's --connect / --namespace flags."""
    return replace(BusSettings.from_flags(connect=connect, namespace=namespace), connect_timeout=CONNECT_TIMEOUT)


def fail(text: str, code: int) -> typer.Exit:
    """Prints `cgda: text` on stderr and returns the Exit to raise."""
    print(f"cgda: {text}", file=sys.stderr)
    return typer.Exit(code)


@contextmanager
def client_node(name: str, settings: BusSettings) -> Iterator[Node]:
    """A session for one tool run; SIGTERM becomes KeyboardInterrupt so cleanup always runs."""
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        node = Node(name, settings, presence=False)
    except ConnectionError as exc:
        raise fail(str(exc), Outcome.NO_ANSWER) from None
    try:
        yield node
    finally:
        node.close()
