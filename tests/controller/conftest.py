"""Fixtures shared by the controller tests."""
from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.controller.hw_sim import Rig
from tests.support import Bus


@pytest.fixture
def rig(bus: Bus) -> Iterator[Rig]:
    """A control board (and Cartesian server) over a real DART world in this process."""
    r = Rig(bus)
    try:
        yield r
    finally:
        r.close()
