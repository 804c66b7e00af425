"""Synthetic demonstrations with known ground truth (thesis 7.1 and 7.2).

`block_moving` stands in for the thesis's block-moving experiment, whose data is not
public: a green block is pushed towards a red one; 13 features; the last demonstrations are
wrong (the red block moves, the green one wanders). `actions` makes MOVE / ROTATE / CLEAN /
PAINT repetitions with the features of Table 7.2. Both sample at the thesis's 25 Hz with
sensor noise and, for the blocks, an occasional tracking glitch as in Fig. 7.2.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .data import Demonstration, DemonstrationSet, Feature

__all__ = ["BLOCK_FEATURES", "BLOCK_LIMITS", "ACTION_FEATURES", "ACTIONS", "block_moving",
           "actions", "block_features"]

RATE_HZ = 25.0  # the thesis's 40 ms feature loop

# The lab code's physical limits for the block features (mm).
BLOCK_LIMITS: dict[str, tuple[float, float]] = {
    "x1": (500, 3000), "y1": (-2000, 2000), "z1": (-1000, 1000),
    "x2": (500, 3000), "y2": (-2000, 2000), "z2": (-1000, 1000),
    "x1-x2": (-2500, 2500), "y1-y2": (-4000, 4000), "z1-z2": (-2000, 2000),
    "|x1-x2|": (0, 2500), "|y1-y2|": (0, 4000), "|z1-z2|": (0, 2000), "dist": (0, 5120),
}
BLOCK_FEATURES: tuple[Feature, ...] = tuple(Feature(n, "mm", lim) for n, lim in BLOCK_LIMITS.items())

RED = np.array([1500.0, 100.0, -250.0])  # red block on the table, robot root frame (mm)


def _min_jerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s ** 2)


def block_features(red: np.ndarray, green: np.ndarray) -> np.ndarray:
    """The 13 features of thesis 7.1 from (N, 3) red and green centroids."""
    diff = red - green
    return np.column_stack([red, green, diff, np.abs(diff), np.linalg.norm(diff, axis=1)])


def block_moving(n_correct: int = 8, n_wrong: int = 2, seed: int = 0,
                 noise_mm: float = 3.0) -> DemonstrationSet:
    """`n_correct` pushes of the green block to the red one from different angles, then
    `n_wrong` wrong demonstrations; durations 8-14 s. One correct demonstration has a
    single-sample glitch of the red centroid (a depth failure, Fig. 7.2)."""
    rng = np.random.default_rng(seed)
    demos = []
    angles = np.linspace(0, 2 * np.pi, n_correct, endpoint=False) + rng.uniform(-0.2, 0.2,
                                                                                n_correct)
    for k in range(n_correct + n_wrong):
        duration = rng.uniform(8.0, 14.0)
        t = np.arange(0.0, duration, 1.0 / RATE_HZ)
        s = _min_jerk((t / duration - 0.1) / 0.8)  # still, push, still
        red = np.tile(RED, (len(t), 1))
        if k < n_correct:
            direction = np.array([np.cos(angles[k]), np.sin(angles[k]), 0.0])
            start = RED + rng.uniform(350, 450) * direction
            end = RED + 70.0 * direction  # touching
            green = start + s[:, None] * (end - start)
        else:
            push = rng.uniform(np.pi / 8, 3 * np.pi / 8)  # the red block is pushed ~400 mm
            red = red + s[:, None] * rng.uniform(350, 450) * np.array([np.cos(push),
                                                                       np.sin(push), 0.0])
            freq, phase = rng.uniform(0.1, 0.4, 2), rng.uniform(0, 2 * np.pi, 2)
            wander = 150.0 * np.sin(2 * np.pi * freq * t[:, None] + phase)  # aimless motion
            green = RED + np.column_stack([rng.uniform(-450, 450, 2) + wander,
                                           np.zeros(len(t))])
        red = red + rng.normal(0.0, noise_mm, red.shape)
        green = green + rng.normal(0.0, noise_mm, green.shape)
        if k == min(2, n_correct - 1):
            red[len(t) // 2] += [0.0, 0.0, 180.0]
        demos.append(Demonstration(t, block_features(red, green), BLOCK_FEATURES,
                                   f"synthetic:block-moving/{k + 1}"))
    return DemonstrationSet(demos)


ACTION_FEATURES: tuple[Feature, ...] = (
    Feature("X", "mm"), Feature("Y", "mm"), Feature("Z", "mm"), Feature("area", "px"),
    Feature("H", ""), Feature("S", ""), Feature("V", ""), Feature("angle", "deg"),
)
_BASE = {"X": 600.0, "Y": 0.0, "Z": 100.0, "area": 4000.0, "H": 30.0, "S": 200.0, "V": 180.0,
         "angle": 0.0}
_NOISE = {"X": 1.5, "Y": 1.5, "Z": 1.5, "area": 10.0, "H": 0.5, "S": 1.0, "V": 1.0,
          "angle": 0.5}
Shape = Callable[[np.ndarray], dict[str, np.ndarray]]


def _move(s: np.ndarray) -> dict[str, np.ndarray]:
    x = 600 + 300 * _min_jerk(s)  # pushed away from the camera: it looks smaller
    return {"X": x, "area": 4000 * (600 / x) ** 2}


def _rotate(s: np.ndarray) -> dict[str, np.ndarray]:
    m = _min_jerk(s)
    return {"angle": 90 * m, "area": 4000 * (1 - 0.4 * np.sin(np.pi * m))}


def _clean(s: np.ndarray) -> dict[str, np.ndarray]:
    phase = 2 * np.pi * _min_jerk(s)  # once round a circle of 300 mm diameter
    return {"Y": 150 * np.sin(phase), "Z": 250 - 150 * np.cos(phase)}


def _paint(s: np.ndarray) -> dict[str, np.ndarray]:
    return {"Y": 150 * np.sin(4 * np.pi * s), "Z": 100 - 150 * s, "area": 500 + 5500 * s,
            "H": 30 + 90 * _min_jerk(s)}


# The features each action changes; the others stay at _BASE.
ACTIONS: dict[str, Shape] = {"MOVE": _move, "ROTATE": _rotate, "CLEAN": _clean, "PAINT": _paint}


def actions(n_repetitions: int = 7, seed: int = 0) -> dict[str, DemonstrationSet]:
    """`n_repetitions` of each of MOVE / ROTATE / CLEAN / PAINT; 6-10 s each, with small
    per-repetition changes of amplitude, offset and speed profile, plus sensor noise."""
    rng = np.random.default_rng(seed)
    out = {}
    for name, shape in ACTIONS.items():
        demos = []
        for k in range(n_repetitions):
            duration = rng.uniform(6.0, 10.0)
            t = np.arange(0.0, duration, 1.0 / RATE_HZ)
            s = (t / t[-1]) ** rng.uniform(0.9, 1.1)
            changed = shape(s)
            gain = rng.uniform(0.98, 1.02)
            columns = []
            for f in ACTION_FEATURES:
                base, noise = _BASE[f.name], _NOISE[f.name]
                nominal = base + gain * (changed.get(f.name, base) - base)
                columns.append(nominal + noise * (rng.normal(0.0, 0.3) + rng.normal(0.0, 1.0,
                                                                                   len(t))))
            values = np.column_stack(columns)
            demos.append(Demonstration(t, values, ACTION_FEATURES,
                                       f"synthetic:{name.lower()}/{k + 1}"))
        out[name] = DemonstrationSet(demos)
    return out
