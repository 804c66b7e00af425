"""Shared fixtures: demonstration files written in the three layouts."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from shared.cgda.data import Demonstration

ICRA2018 = Path(__file__).resolve().parents[2] / ".." / "shared" / "datasets" / "icra2018"


def write_lab(path: Path, demo: Demonstration) -> Path:
    """The lab recorder's headerless `t values…` layout."""
    np.savetxt(path, np.column_stack([demo.t, demo.values]), fmt="%.6f")
    return path


def write_yarp(path: Path, demo: Demonstration, t0: float = 1.5e9) -> Path:
    """YARP datadumper's `id timestamp values…` layout."""
    ids = np.arange(len(demo.t))
    np.savetxt(path, np.column_stack([ids, demo.t + t0, demo.values]),
               fmt=["%d", "%.6f"] + ["%.6f"] * demo.values.shape[1])
    return path


@pytest.fixture
def icra2018() -> Path:
    if not ICRA2018.is_dir():
        pytest.skip(f"icra2018 dataset not found at {ICRA2018} (expected ../shared/datasets "
                    f"beside the project)")
    return ICRA2018
