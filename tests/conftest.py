"""Shared fixtures; the helpers behind them live in tests/support.py."""
from __future__ import annotations

from typing import Iterator

import pytest

from tests.support import Bus


@pytest.fixture
def bus() -> Iterator[Bus]:
    """An isolated Zenoh network (router on a fresh port, fresh namespace), closed after the test."""
    b = Bus()
    try:
        yield b
    finally:
        b.close()
