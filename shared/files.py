"""Durable file writes, shared by every writer of results (libraries, checkpoints, reports, recordings).

A crash, a SIGKILL or a full disk leaves either the old file or the new one, never a mix: the data
goes to a unique temporary file beside the target (two writers never share one), is flushed to
disk, and is renamed over the target; the folder is synced so the rename itself survives a power
loss. Files are readable by others as the umask allows (mkstemp's 0600 would hide reports).
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


UMASK = _umask()
"""Read once: reading it means setting it, which races with other threads creating files."""


def write_atomic(path: str | Path, data: bytes | str, mode: int | None = None) -> Path:
    """Writes `data` to `path` atomically and durably; `mode` defaults to 0666 less the umask."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~UMASK if mode is None else mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    sync_folder(path.parent)
    return path


def sync_folder(folder: str | Path) -> None:
    """Makes the folder's entries (a renamed or new file) durable, as a file's own fsync does not."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_json(path: str | Path, data: Any, indent: int | None = 1) -> Path:
    """`write_atomic` of strict JSON (NaN and infinity refused, as a reader in another language would)."""
    return write_atomic(path, json.dumps(data, indent=indent, allow_nan=False))
