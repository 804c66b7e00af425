"""Planner test helpers: scripted demonstrations on disk and a planner process on the test bus."""
from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from modules.cgda_planner import demonstrations
from shared.scene import load_scene

SCENE = "apps/scenes/paint_wall.yaml"
ORDER = [0, 1, 2, 3]


@pytest.fixture
def paint_demos(tmp_path: Path) -> Path:
    """A folder of scripted PAINT demonstrations of the bottom row (4 squares, one wrong repetition)."""
    folder = tmp_path / "demos"
    demonstrations.paint(folder, load_scene(SCENE).wall, ORDER)
    return folder


def wait_for_file(path: Path, timeout: float, proc=None, bus=None) -> dict:
    """The JSON in `path` once it exists; fails early, with its output, if `proc` of `bus` ends first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists():
            return json.loads(path.read_text())
        if proc is not None and proc.poll() is not None:
            out = bus.output(proc) if bus is not None else ""
            raise AssertionError(f"the planner exited with {proc.returncode} before {path.name}:\n{out[-3000:]}")
        time.sleep(0.05)
    raise AssertionError(f"no {path} within {timeout} s")
