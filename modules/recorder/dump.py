"""YARP datadumper files: `data.log` lines `id timestamp values…` and an `info.log` beside them.

One folder per recorded key (its chunks become sub-folders: `tracker/marker/features/`), as
datadumper makes one folder per port. Each sample is one `write()` of one whole line on an
append-only file, so a crash loses at most the sample being written and never leaves half a line.
Numbers are written in their shortest round-trip form, so a replayed and re-recorded stream is
identical. `info.log` holds datadumper's `Type:` and connection lines plus what a player needs to
rebuild the messages (schema, object, names, units), and the markers that tell a reader how the
recording ended: `begin:` on disk before the first sample, `end: complete|interrupted` written last
at `close()`, once the data is fsynced; a stream cut by SIGKILL has no `end:` (`recording_state`).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from shared.bus.codec import DecodeError, array_from_wire
from shared.cgda.data import BEGIN, END, INFO_FILE, RECORDED, Recording
from shared.files import sync_folder

MSGPACK = "application/msgpack;"


@dataclass(frozen=True)
class Sample:
    """One message reduced to a row of numbers, with what names them."""
    schema: str
    values: np.ndarray
    names: tuple[str, ...]
    units: tuple[str, ...]
    object: str
    stamp: float
    valid: bool = True


def _array(body: dict[str, Any], field: str) -> np.ndarray:
    return np.asarray(array_from_wire(body[field]), float).reshape(-1)


def _features(body: dict[str, Any]) -> tuple[np.ndarray, list[str], list[str], str, bool]:
    return _array(body, "values"), body["names"], body.get("units") or [], body["object"], body.get("valid", True)


def _joints(body: dict[str, Any]) -> tuple[np.ndarray, list[str], list[str], str, bool]:
    names = body["names"]
    return _array(body, "position"), names, ["deg"] * len(names), "", True


def _scene(body: dict[str, Any]) -> tuple[np.ndarray, list[str], list[str], str, bool]:
    return np.array([float(body["percent"])]), ["painted"], ["%"], "scene", True


FLATTEN = {"cgda.Features/1": _features, "cgda.JointState/1": _joints, "cgda.SceneState/1": _scene}
"""What a row is for each schema the recorder understands: features, joint positions, painted %."""


def flatten(key: str, encoding: str, payload: bytes) -> Sample:
    """The row a sample contributes; raises DecodeError naming the key and what is wrong."""
    schema = encoding.removeprefix(MSGPACK) if encoding.startswith(MSGPACK) else encoding
    fn = FLATTEN.get(schema)
    if fn is None:
        raise DecodeError(f"{key}: cannot record schema {schema!r}; recordable: {', '.join(FLATTEN)}")
    try:
        body = msgspec.msgpack.decode(payload)
        values, names, units, obj, valid = fn(body)
        stamp = float(body.get("stamp", 0.0))
    except (msgspec.DecodeError, DecodeError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise DecodeError(f"{key}: malformed {schema}: {exc}") from None
    if len(names) != values.size or (units and len(units) != values.size):
        raise DecodeError(f"{key}: {values.size} values but {len(names)} names / {len(units)} units")
    if valid and not np.isfinite(values).all():
        raise DecodeError(f"{key}: non-finite value in a sample marked valid")
    return Sample(schema, values, tuple(map(str, names)), tuple(map(str, units)), str(obj), stamp, bool(valid))


def number(x: float) -> str:
    """Shortest text that reads back as the same float (integers without a decimal point)."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else repr(float(x))


class StreamWriter:
    """`data.log` + `info.log` of one key in one demonstration folder."""

    def __init__(self, folder: Path, key: str, first: Sample) -> None:
        self.folder, self.key, self.first = folder, key, first
        self.samples = self.invalid = 0
        folder.mkdir(parents=True, exist_ok=True)
        now = time.time()
        self._info(f"Type: Bottle;\n[{now:.6f}] {key} [connected]\nkey: {key}\nschema: {first.schema}\n"
                   f"object: {first.object}\nnames: {' '.join(first.names)}\nunits: {' '.join(first.units)}\n"
                   f"{BEGIN}: {now:.6f}\n")
        sync_folder(folder)               # the begin marker is on disk before any data can be
        self._fd = os.open(folder / RECORDED, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)

    def _info(self, text: str) -> None:
        with open(self.folder / INFO_FILE, "a") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())

    def write(self, seq: int, sample: Sample) -> None:
        """Appends one line; a sample of an object not seen is counted, not written as numbers."""
        if sample.names != self.first.names:
            raise DecodeError(f"{self.key}: names changed from {list(self.first.names)} to {list(sample.names)}")
        if not sample.valid:
            self.invalid += 1
            return
        line = " ".join([str(seq), number(sample.stamp), *map(number, sample.values)]) + "\n"
        os.write(self._fd, line.encode())
        self.samples += 1

    def close(self, ended: bool = True) -> None:
        """Data to disk, then the end marker: `complete`, or `interrupted` when the demonstration
        had not `ended` (the recorder was stopped in the middle of it)."""
        os.fsync(self._fd)
        os.close(self._fd)
        sync_folder(self.folder)
        state = Recording.COMPLETE if ended else Recording.INTERRUPTED
        self._info(f"[{time.time():.6f}] {self.key} [disconnected]\nsamples: {self.samples}\n"
                   f"invalid: {self.invalid}\n{END}: {state}\n")

