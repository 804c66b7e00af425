"""Small real kinematic worlds for the execution tests: a planar 3-link arm and a PAINT-like wall."""
from __future__ import annotations

import numpy as np
import pytest


class PlanarArm:
    """A planar 3-link arm; as an evaluator its features are the hand X, Y (mm) at every point."""
    links = np.array([0.40, 0.30, 0.20])                                   # m
    limits = np.array([[-30.0, 120.0], [-10.0, 130.0], [-10.0, 130.0]])    # deg

    def fk(self, q_deg: np.ndarray) -> np.ndarray:
        """Hand position in mm for joint angles `[..., 3]` in degrees."""
        angles = np.cumsum(np.radians(q_deg), axis=-1)
        return 1000.0 * np.stack([(self.links * np.cos(angles)).sum(-1),
                                  (self.links * np.sin(angles)).sum(-1)], axis=-1)

    def __call__(self, trajectories: np.ndarray) -> np.ndarray:
        return self.fk(trajectories)


@pytest.fixture
def arm() -> PlanarArm:
    return PlanarArm()


class PaintWall:
    """PAINT-like world: squares on a plane turn painted when the hand passes within `radius`.

    The arm starts at `home` and moves linearly in joint space through the waypoints
    (`substeps` samples per segment), so what is painted depends on the whole past motion;
    the feature is the % of squares painted after each waypoint.
    """

    def __init__(self, arm: PlanarArm, centres_mm: np.ndarray, radius_mm: float, home: np.ndarray,
                 substeps: int = 8) -> None:
        self.arm, self.centres, self.radius, self.home, self.substeps = arm, centres_mm, radius_mm, home, substeps

    def painted(self, trajectories: np.ndarray) -> np.ndarray:
        """`[B, P, dof]` joint trajectories → `[B, P, squares]` painted flags after each point."""
        B, P, dof = trajectories.shape
        path = np.concatenate([np.broadcast_to(self.home, (B, 1, dof)), trajectories], axis=1)
        s = np.linspace(0.0, 1.0, self.substeps, endpoint=False)[1:, None]
        samples = path[:, :-1, None, :] + (path[:, 1:, None, :] - path[:, :-1, None, :]) * s
        samples = np.concatenate([samples, path[:, 1:, None, :]], axis=2)     # [B, P, substeps, dof]
        hand = self.arm.fk(samples)
        near = np.linalg.norm(hand[..., None, :] - self.centres, axis=-1) < self.radius
        return np.maximum.accumulate(near.any(axis=2), axis=1)

    def __call__(self, trajectories: np.ndarray) -> np.ndarray:
        return 100.0 * self.painted(trajectories).mean(axis=2, keepdims=True)


@pytest.fixture
def circle() -> np.ndarray:
    """8 points round a 300 mm-diameter circle inside the arm's workspace (mm)."""
    t = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    return np.stack([450.0 + 150.0 * np.cos(t), 350.0 + 150.0 * np.sin(t)], axis=1)


@pytest.fixture
def wall(arm: PlanarArm) -> PaintWall:
    """Six squares on an arc round the arm, starting with the hand straight up."""
    centres = np.array([[-400.0, 500.0], [-200.0, 600.0], [0.0, 650.0], [200.0, 600.0], [400.0, 500.0],
                        [500.0, 300.0]])
    return PaintWall(arm, centres, radius_mm=50.0, home=np.array([90.0, 0.0, 0.0]))


@pytest.fixture
def counting():
    """Factory: wrap an evaluator in a `Counting` recorder."""
    return Counting


class Counting:
    """Wraps an evaluator to record how many rollouts it ran and the extreme joint values asked."""

    def __init__(self, evaluate) -> None:
        self.evaluate, self.rollouts = evaluate, 0
        self.low, self.high = np.inf, -np.inf

    def __call__(self, trajectories: np.ndarray) -> np.ndarray:
        self.rollouts += len(trajectories)
        self.low = np.minimum(self.low, trajectories.min(axis=(0, 1)))
        self.high = np.maximum(self.high, trajectories.max(axis=(0, 1)))
        return self.evaluate(trajectories)
