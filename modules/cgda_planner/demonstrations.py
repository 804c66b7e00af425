"""Scripted demonstrations of CLEAN and PAINT in the simulated scene, as CSV recordings.

The motions are the scripted ones (`shared.scripted`, the paths the demonstrator shows the camera),
measured as the tracker would at the thesis's 25 Hz with sensor noise: the marker's centroid (mm,
root frame) for CLEAN; for PAINT the wall the marker paints (% painted and the painted region's
centroid, by the simulator's paint rule). Each set ends with one wrong repetition that
demonstration selection (DMF) has to discard.

- CLEAN (thesis 7.3.1): the marker once round a circle of 30 cm diameter in the frontal plane.
- PAINT (thesis 7.3.2): the squares of the wall painted one per second in a given order.

`features` chooses the columns recorded (default: all of the action's): PAINT with
`["painted"]` is the thesis's own feature, whose goal is then the number of squares painted
(`features.WallGoal`); with the centroid too, the squares in the demonstrated order.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from shared import scripted
from shared.scene import PaintWall, WallSpec

from .features import SPATIAL, WALL, FeatureMap

RATE_HZ = 25.0
RECORDED = {"clean": SPATIAL, "paint": WALL}
"""The features each kind of scripted demonstration can record."""
UNITS = {"X": "mm", "Y": "mm", "Z": "mm", "painted": "%", "painted_Y": "mm", "painted_Z": "mm"}


def columns(kind: str, features: Sequence[str] | None) -> list[int]:
    """Indices into `RECORDED[kind]` of the chosen `features` (all when None), refusing any the
    scripted `kind` demonstrations do not record."""
    available = RECORDED[kind]
    if features is None:
        return list(range(len(available)))
    unknown = [f for f in features if f not in available]
    if unknown or not features:
        raise ValueError(f"scripted {kind} demonstrations: features {list(features)}: choose one or more of "
                         f"{list(available)}" + (f" ({unknown} are not recorded)" if unknown else ""))
    return [list(available).index(f) for f in features]


def _write(path: Path, t: np.ndarray, values: np.ndarray, names: Sequence[str]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = np.column_stack([t, values])
    header = ["t [s]", *(f"{n} [{UNITS[n]}]" for n in names)]
    np.savetxt(path, rows, delimiter=",", header=",".join(header), comments="", fmt="%.4f")
    return path


def clean(folder: Path, centre_mm: Sequence[float], repetitions: int = 6, seed: int = 0,
          noise_mm: float = 2.0, features: Sequence[str] | None = None) -> list[Path]:
    """`repetitions` CLEAN demonstrations of about 10 s round `centre_mm` (root frame), plus a wrong one."""
    chosen = columns("clean", features)
    rng = np.random.default_rng(seed)
    demos = scripted.demonstrations("clean", repetitions + 1, rng, bad=1, duration=10.0,
                                    centre=np.asarray(centre_mm, float) / 1000.0)
    paths = []
    for k, d in enumerate(demos):
        d = d.resampled(RATE_HZ)
        xyz = 1000.0 * d.paths["marker"] + rng.normal(0.0, noise_mm, (len(d.t), 3))
        paths.append(_write(folder / f"clean-{k + 1:02d}.csv", d.t, xyz[:, chosen], [SPATIAL[c] for c in chosen]))
    return paths


def paint(folder: Path, wall: WallSpec, order: Sequence[int], repetitions: int = 5, seed: int = 0,
          noise: float = 0.2, features: Sequence[str] | None = None) -> list[Path]:
    """`repetitions` PAINT demonstrations painting `order`, one square per second, plus a wrong one
    (the reverse order, stopped halfway); the features of the wall the marker paints."""
    chosen = columns("paint", features)
    measure = FeatureMap(WALL, wall)         # every wall feature is drawn, so the noise is the same whichever are kept
    rng = np.random.default_rng(seed)
    demos = scripted.demonstrations("paint", repetitions + 1, rng, bad=1, duration=float(len(order)),
                                    wall=wall, order=order)
    paths = []
    for k, d in enumerate(demos):
        d = d.resampled(RATE_HZ)
        painted = PaintWall(wall)
        percent = painted.paint_path(d.paths["marker"])
        counts = np.rint(percent / 100.0 * measure.squares).astype(int)
        values = np.array([measure.row(1000.0 * p, pct, painted.order[:c])
                           for p, pct, c in zip(d.paths["marker"], percent, counts)])
        values += rng.normal(0.0, noise, values.shape)
        paths.append(_write(folder / f"paint-{k + 1:02d}.csv", d.t, values[:, chosen], [WALL[c] for c in chosen]))
    return paths
