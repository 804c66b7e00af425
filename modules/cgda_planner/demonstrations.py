"""Scripted demonstrations of CLEAN and PAINT in the simulated scene, as CSV recordings.

They stand in for a person demonstrating in front of the camera: what the tracker would record
of the object (its centroid, mm, root frame) or of the wall (% painted and the painted region's
centroid), at the thesis's 25 Hz, with per-repetition changes of speed, size and timing, sensor
noise, and one wrong repetition that demonstration selection (DMF) has to discard.

- CLEAN (thesis 7.3.1): the marker once round a circle of 30 cm diameter in the frontal plane.
- PAINT (thesis 7.3.2): the squares of the wall painted one per second in a given order.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from modules.dart_sim.scene import WallSpec

from .features import FeatureMap

RATE_HZ = 25.0


def _write(path: Path, t: np.ndarray, values: np.ndarray, header: Sequence[str]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = np.column_stack([t, values])
    np.savetxt(path, rows, delimiter=",", header=",".join(["t [s]", *header]), comments="", fmt="%.4f")
    return path


def clean(folder: Path, centre_mm: Sequence[float], repetitions: int = 6, seed: int = 0,
          diameter_mm: float = 300.0, noise_mm: float = 2.0) -> list[Path]:
    """`repetitions` CLEAN demonstrations round `centre_mm` (root frame), plus a wrong one (a line)."""
    rng = np.random.default_rng(seed)
    centre = np.asarray(centre_mm, float)
    paths = []
    for k in range(repetitions + 1):
        duration = rng.uniform(9.0, 11.0)
        t = np.arange(0.0, duration, 1.0 / RATE_HZ)
        s = (t / t[-1]) ** rng.uniform(0.9, 1.1)
        radius = diameter_mm / 2 * rng.uniform(0.97, 1.03)
        phase = 2 * np.pi * s
        if k < repetitions:
            offset = np.stack([np.zeros_like(s), radius * np.sin(phase), radius * np.cos(phase)], axis=1)
        else:                                        # wrong: a straight wipe across instead of a circle
            offset = np.stack([np.zeros_like(s), radius * (2 * s - 1), np.zeros_like(s)], axis=1)
        xyz = centre + offset + rng.normal(0.0, noise_mm, offset.shape)
        paths.append(_write(folder / f"clean-{k + 1:02d}.csv", t, xyz, ["X [mm]", "Y [mm]", "Z [mm]"]))
    return paths


def paint(folder: Path, wall: WallSpec, order: Sequence[int], repetitions: int = 5, seed: int = 0,
          noise: float = 0.2) -> list[Path]:
    """`repetitions` PAINT demonstrations painting `order`, one square per second, plus a wrong one.

    The recording starts as the first square turns painted, and square k turns painted just after
    the k-th second starts (jitter of about 1 % of a second), so the interval means of the
    generalization are close to whole numbers of squares. The wrong repetition paints the
    squares in reverse order and stops halfway.
    """
    features = FeatureMap(("painted", "painted_Y", "painted_Z"), wall)
    rng = np.random.default_rng(seed)
    n = len(order)
    paths = []
    for k in range(repetitions + 1):
        duration = n * rng.uniform(0.95, 1.05)
        t = np.arange(0.0, duration, 1.0 / RATE_HZ)
        when = (np.arange(n) + rng.uniform(0.005, 0.015, n)) * duration / n
        when[0] = 0.0
        sequence = list(order) if k < repetitions else list(order[::-1][: n // 2])
        done = np.searchsorted(when[: len(sequence)], t, side="right")
        values = np.array([features.row(np.zeros(3), 100.0 * d / features.squares, sequence[:d]) for d in done])
        values += rng.normal(0.0, noise, values.shape)
        paths.append(_write(folder / f"paint-{k + 1:02d}.csv", t, values,
                            ["painted [%]", "painted_Y [mm]", "painted_Z [mm]"]))
    return paths
