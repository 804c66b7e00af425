"""One DART world per scene for the simulator tests (loading TEO's URDF takes a moment)."""
from __future__ import annotations

import numpy as np
import pytest

from shared.scene import load_scene
from shared.sim.world import SimWorld
from shared.robot import fk_batch, load_robot


@pytest.fixture(scope="module")
def teo():
    return load_robot("teo")


@pytest.fixture
def paint_world(teo) -> SimWorld:
    return SimWorld(teo, load_scene("paint_wall"))


def config_near(part, point: np.ndarray, seed: int = 0) -> np.ndarray:
    """An in-limit joint vector (deg) whose tool point is closest to `point` among 100k samples."""
    q = np.random.default_rng(seed).uniform(part.lower, part.upper, (100_000, part.dof))
    return q[np.argmin(np.linalg.norm(fk_batch(part, q)[:, :3, 3] - point, axis=1))]


def settle(world: SimWorld, part: str, target: np.ndarray, limit_s: float = 2.0) -> float:
    """Commands a position and steps until every joint is within 0.05°; returns the simulated time."""
    world.command(part, "pos", target)
    t0 = world.time
    while world.time - t0 < limit_s:
        world.step(10)
        if np.abs(world.positions(part) - target).max() < 0.05:
            break
    return world.time - t0
