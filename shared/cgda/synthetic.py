"""Synthetic demonstrations with known ground truth (thesis 7.1 and 7.2), as feature sets.

The motions are the scripted ones (`shared.scripted`), the paths the demonstrator shows the
camera; here they are measured as a tracker would, at the thesis's 25 Hz with sensor noise.
`block_moving` stands in for the thesis's block-moving experiment, whose data is not public: the
block task on a table at the thesis's place and scale, the green block pushed to the red one from
sides all round it; 13 features; the last demonstrations are wrong (the red block moves, the green
one wanders); one correct demonstration has a tracking glitch as in Fig. 7.2. `actions` measures
MOVE / ROTATE / CLEAN / PAINT in the demos scene with the features of Table 7.2.
"""
from __future__ import annotations

import colorsys

import numpy as np

from shared import scripted
from shared.scene import PaintWall, WallSpec

from .data import Demonstration, DemonstrationSet, Feature

__all__ = ["BLOCK_FEATURES", "BLOCK_LIMITS", "THESIS_TABLE", "ACTION_FEATURES", "ACTIONS", "OBJECTS", "block_moving",
           "actions", "block_features", "action_features"]

RATE_HZ = 25.0  # the thesis's 40 ms feature loop

# The lab code's physical limits for the block features (mm).
BLOCK_LIMITS: dict[str, tuple[float, float]] = {
    "x1": (500, 3000), "y1": (-2000, 2000), "z1": (-1000, 1000),
    "x2": (500, 3000), "y2": (-2000, 2000), "z2": (-1000, 1000),
    "x1-x2": (-2500, 2500), "y1-y2": (-4000, 4000), "z1-z2": (-2000, 2000),
    "|x1-x2|": (0, 2500), "|y1-y2|": (0, 4000), "|z1-z2|": (0, 2000), "dist": (0, 5120),
}
BLOCK_FEATURES: tuple[Feature, ...] = tuple(Feature(n, "mm", lim) for n, lim in BLOCK_LIMITS.items())

# The thesis's table, robot root frame: the red block 1.5 m ahead, the green one 35-45 cm away.
THESIS_TABLE = scripted.Table(red=(1.5, 0.1, -0.25), reach=(0.35, 0.45), touch=0.07, sides=(0.0, 360.0))


def block_features(red: np.ndarray, green: np.ndarray) -> np.ndarray:
    """The 13 features of thesis 7.1 from (N, 3) red and green centroids."""
    diff = red - green
    return np.column_stack([red, green, diff, np.abs(diff), np.linalg.norm(diff, axis=1)])


def block_moving(n_correct: int = 8, n_wrong: int = 2, seed: int = 0,
                 noise_mm: float = 3.0) -> DemonstrationSet:
    """`n_correct` pushes of the green block to the red one from sides evenly round it, then
    `n_wrong` wrong demonstrations; about 9-13 s each. One correct demonstration has a
    single-sample glitch of the red centroid (a depth failure, Fig. 7.2)."""
    rng = np.random.default_rng(seed)
    sides = np.linspace(0.0, 360.0, n_correct, endpoint=False) + rng.uniform(-11.5, 11.5, n_correct)
    demos = []
    for k in range(n_correct + n_wrong):
        side = sides[k] if k < n_correct else None
        d = scripted.blocks(rng, k >= n_correct, 11.0, THESIS_TABLE, side).resampled(RATE_HZ)
        red, green = (1000.0 * d.paths[b] + rng.normal(0.0, noise_mm, (len(d.t), 3)) for b in ("red", "green"))
        if k == min(2, n_correct - 1):
            red[len(d.t) // 2] += [0.0, 0.0, 180.0]
        demos.append(Demonstration(d.t, block_features(red, green), BLOCK_FEATURES,
                                   f"synthetic:block-moving/{k + 1}"))
    return DemonstrationSet(demos)


ACTION_FEATURES: tuple[Feature, ...] = (
    Feature("X", "mm"), Feature("Y", "mm"), Feature("Z", "mm"), Feature("area", "px"),
    Feature("H", ""), Feature("S", ""), Feature("V", ""), Feature("angle", "deg"),
)
_NOISE = np.array([1.5, 1.5, 1.5, 10.0, 0.5, 1.0, 1.0, 0.5])   # per feature, as ACTION_FEATURES
FOCAL_PX = 525.0                                                # the Xtion's fx = fy
# The objects of the demos scene (modules/demonstrator/scenes/demos.yaml): colour (RGB) and the
# area of the face they show the camera (m²): the marker a 3 cm sphere, the bar a 16 × 4 cm face.
OBJECTS: dict[str, tuple[tuple[int, int, int], float]] = {"marker": ((255, 220, 0), np.pi * 0.03**2),
                                                          "bar": ((40, 40, 255), 0.16 * 0.04)}
ACTIONS = ("MOVE", "ROTATE", "CLEAN", "PAINT")


def _painted(marker: np.ndarray, wall: WallSpec) -> tuple[np.ndarray, np.ndarray]:
    """The paint the marker leaves on `wall`: its centroid (T, 3) and area (T,) in m² (before any,
    the wall's centre and 0)."""
    paint = PaintWall(wall)
    counts = np.rint(paint.paint_path(marker) / 100 * len(paint.centres)).astype(int)
    centroid = np.array([paint.centres[paint.order[:c] if c else slice(None)].mean(axis=0) for c in counts])
    return centroid, counts * wall.square**2


def action_features(d: scripted.Demonstration) -> np.ndarray:
    """Table 7.2's features of what a repetition changes, as the head camera sees it: position (mm),
    apparent area (px, from its depth), colour (OpenCV's HSV), angle on screen. PAINT changes the
    paint on the patch (its area grows, in the paint's colour); the others move one object."""
    angle = np.zeros(len(d.t))
    if d.action == "paint":
        position, face = _painted(d.paths["marker"], scripted.PATCH)
        colour = scripted.PATCH.painted_colour
    else:
        ((name, position),) = d.paths.items()
        colour, face = OBJECTS[name]
        if name in d.rpy:
            angle = scripted.seen_angle(d.rpy[name])
    depth = (position - scripted.CAMERA) @ scripted.view_axis()
    h, s, v = colorsys.rgb_to_hsv(*(c / 255 for c in colour))
    return np.column_stack([1000.0 * position, FOCAL_PX**2 * face / depth**2,
                            np.tile([180 * h, 255 * s, 255 * v], (len(d.t), 1)), angle])


def actions(n_repetitions: int = 7, seed: int = 0) -> dict[str, DemonstrationSet]:
    """`n_repetitions` of each of MOVE / ROTATE / CLEAN / PAINT, about 8 s each, with a person's
    variations (`shared.scripted`) plus sensor noise (a per-repetition offset and per sample)."""
    rng = np.random.default_rng(seed)
    out = {}
    for name in ACTIONS:
        demos = []
        for k, d in enumerate(scripted.demonstrations(name.lower(), n_repetitions, rng, duration=8.0)):
            d = d.resampled(RATE_HZ)
            values = action_features(d) + _NOISE * (rng.normal(0.0, 0.3, len(_NOISE))
                                                    + rng.normal(0.0, 1.0, (len(d.t), len(_NOISE))))
            demos.append(Demonstration(d.t, values, ACTION_FEATURES, f"synthetic:{name.lower()}/{k + 1}"))
        out[name] = DemonstrationSet(demos)
    return out
