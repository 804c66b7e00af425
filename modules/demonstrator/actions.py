"""Scripted demonstrations of the thesis's actions, as a person would give them (ch. 7.1–7.3).

`demonstration(action, rng, bad)` returns object paths sampled at `RATE` Hz in the robot's root
frame (m), and orientations (roll pitch yaw, deg) for the objects it turns. Each repetition
differs as a person's do: its duration (±25 %), where it is done (a few cm), a smooth but uneven
speed profile, and a small physiological tremor (~1 mm, 8–12 Hz). A bad repetition does the
wrong thing, as the thesis's incorrect demonstrations.

The hand-held actions happen where TEO's left arm reaches (every point of the CLEAN circle, with
the marker held as in the CLEAN scene) and the head camera sees, so what TEO is shown it can redo.

- clean:  the marker once round a circle of 30 cm diameter, orientation kept (ch. 7.3.1);
- move:   the marker carried 30 cm sideways and put down;
- rotate: the bar turned in place about the head camera's optical axis, 70–95° counter-clockwise
          as the camera sees it; in a bad repetition it is turned a little the other way;
- paint:  the marker in up-and-down strokes across a 30 cm patch, as with a brush;
- blocks: the green block brought next to the red one from a different side each time; in a
          bad repetition the red block is moved and the green one wanders (ch. 7.1).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

RATE = 50.0                     # Hz: how often a pose is sent to the simulator
ACTIONS = ("clean", "move", "paint", "rotate", "blocks")
HAND = np.array([0.66, 0.2, 0.42])       # where the hand-held actions happen (scene demos.yaml)
SPREAD = np.array([0.01, 0.015, 0.015])  # how far from HAND a repetition may be done (m, each way)
BAR = np.array([0.66, -0.2, 0.42])       # where the bar is turned: the right arm's mirror of HAND
VIEW_PITCH = 25.0                        # the demos scene's camera tilt (deg) at TEO's zero pose
RED, GREEN = np.array([0.55, 0.12, 0.2]), np.array([0.55, -0.15, 0.2])     # blocks on the table, below CLEAN


@dataclass(frozen=True)
class Demonstration:
    """Poses over time: `paths[object]` is (T, 3) metres at times `t` (s, from 0); `rpy[object]`
    is (T, 3) roll pitch yaw (deg, fixed axes x y z) for the objects the hand turns."""
    action: str
    t: np.ndarray
    paths: dict[str, np.ndarray]
    bad: bool
    rpy: dict[str, np.ndarray] = field(default_factory=dict)


def _progress(n: int, rng: np.random.Generator) -> np.ndarray:
    """0 → 1 over n samples: minimum-jerk, warped so the speed peaks earlier or later each time."""
    tau = np.linspace(0.0, 1.0, n) ** rng.uniform(0.75, 1.33)
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5


def _tremor(n: int, rng: np.random.Generator, amplitude: float = 0.001) -> np.ndarray:
    t = np.arange(n)[:, None] / RATE
    freq, phase = rng.uniform(8.0, 12.0, 3), rng.uniform(0, 2 * np.pi, 3)
    return amplitude * np.sin(2 * np.pi * freq * t + phase)


def demonstration(action: str, rng: np.random.Generator, bad: bool = False, duration: float = 5.0) -> Demonstration:
    """One repetition of `action`; `duration` is the mean, each repetition varies about it."""
    if action not in ACTIONS:
        raise ValueError(f"unknown action {action!r}; actions: {', '.join(ACTIONS)}")
    n = max(int(duration * rng.uniform(0.8, 1.25) * RATE), 10)
    s = _progress(n, rng)
    here = HAND + rng.uniform(-1, 1, 3) * SPREAD
    rpy: dict[str, np.ndarray] = {}
    if action == "clean":
        radius = 0.15 * rng.uniform(0.95, 1.05) * (0.4 if bad else 1.0)
        turn = s * 2 * np.pi * (0.5 if bad else 1.0) + rng.uniform(-0.2, 0.2)
        paths = {"marker": here + radius * np.stack([np.zeros(n), np.cos(turn), np.sin(turn)], axis=1)}
    elif action == "move":
        start = here + [0, 0.15, 0]
        end = here + ([0, 0.1, 0.2] if bad else [0, -0.15, 0])
        lift = 0.04 * np.sin(np.pi * s)[:, None] * [0, 0, 1]
        paths = {"marker": start + s[:, None] * (end - start) + lift}
    elif action == "paint":
        strokes = 1 if bad else 3
        across = (s - 0.5) * 0.3
        updown = 0.15 * np.sin(np.pi * strokes * 2 * s) * (0.3 if bad else 1.0)
        paths = {"marker": here + np.stack([np.zeros(n), across, updown], axis=1)}
    elif action == "rotate":
        start = rng.uniform(-40, -30)
        turn = -rng.uniform(10, 25) if bad else rng.uniform(70, 95)
        angle = start + s * turn + _tremor(n, rng, amplitude=0.3)[:, 0]        # the wrist trembles too (deg)
        paths = {"bar": np.repeat((BAR + rng.uniform(-1, 1, 3) * SPREAD)[None], n, axis=0)}
        rpy = {"bar": turned_about_view(angle)}
    else:
        red = RED + rng.normal(0, 0.003, 3) * [1, 1, 0]
        a = np.radians(rng.uniform(-30, 60))                 # the side it comes from, on the table
        towards = np.array([np.sin(a), -np.cos(a), 0.0])
        green0, green1 = red + 0.25 * towards, red + 0.08 * towards
        red_path = np.repeat(red[None], n, axis=0)
        if bad:
            red_path = red + s[:, None] * [rng.uniform(-0.1, 0.05), rng.uniform(0.05, 0.12), 0]
            green1 = red + [rng.uniform(-0.1, 0.05), rng.uniform(-0.3, -0.15), 0]
        paths = {"red": red_path, "green": green0 + s[:, None] * (green1 - green0)}
    # the hand trembles; an object left on the table does not
    paths = {k: p + _tremor(n, rng) if k in rpy or np.ptp(p, axis=0).max() > 0.005 else p
             for k, p in paths.items()}
    return Demonstration(action, np.arange(n) / RATE, paths, bad, rpy)


def view_axis(pitch_deg: float = VIEW_PITCH) -> np.ndarray:
    """The head camera's optical axis in the root frame: forward, tilted down by `pitch_deg`."""
    p = np.radians(pitch_deg)
    return np.array([np.cos(p), 0.0, -np.sin(p)])


def turned_about_view(angle_deg: np.ndarray, pitch_deg: float = VIEW_PITCH) -> np.ndarray:
    """Roll pitch yaw (T, 3) of an object turned by `angle_deg` counter-clockwise as the camera
    sees it: from facing the camera (its x axis on the optical axis, its y axis across the image),
    about the optical axis. Counter-clockwise on screen is a right-hand turn about the axis
    pointing back at the camera, so the tracker's angle reads `angle_deg`."""
    facing = Rotation.from_euler("y", pitch_deg, degrees=True)
    turns = Rotation.from_rotvec(-np.radians(np.asarray(angle_deg, float))[:, None] * view_axis(pitch_deg))
    return (turns * facing).as_euler("xyz", degrees=True)
