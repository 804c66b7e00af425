"""Key names: YARP's `/teo/leftArm/state:o` is our `teo/leftArm/state`.

Keys are checked when a module or app is loaded, so a typo fails at start with the key named,
not as silence on the wire.
"""
from __future__ import annotations

import re

import zenoh

_CHUNK = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$")


class InvalidKey(ValueError):
    """An invalid key expression or key chunk."""


def validate_chunk(chunk: str, what: str) -> str:
    """A single key chunk such as a prefix or a module name: no '/', no wildcards, no '@'."""
    if not isinstance(chunk, str) or not _CHUNK.match(chunk):
        raise InvalidKey(f"invalid {what} {chunk!r}: use letters, digits, '_', '-', '.' (one key chunk)")
    return chunk


def validate_key(expr: str, what: str = "key") -> str:
    """A Zenoh key expression in canonical form (e.g. `teo/*/state`)."""
    try:
        canonical = str(zenoh.KeyExpr(expr))
    except (zenoh.ZError, TypeError) as exc:
        raise InvalidKey(f"invalid {what} {expr!r}: {exc}") from exc
    if canonical != expr:
        raise InvalidKey(f"invalid {what} {expr!r}: not canonical (did you mean {canonical!r}?)")
    return expr


def join(*chunks: str) -> str:
    """Joins chunks into a key, e.g. join('teoSim', 'hw', 'leftArm', 'state')."""
    return validate_key("/".join(c.strip("/") for c in chunks if c))


def alive_key(module: str) -> str:
    return f"@alive/{validate_chunk(module, 'module name')}"


def meta_key(module: str) -> str:
    return f"@meta/{validate_chunk(module, 'module name')}"
