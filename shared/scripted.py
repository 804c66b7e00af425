"""Scripted demonstrations: each action's object paths, defined once, as a person gives them (ch. 7.1–7.3).

A `Demonstration` is poses over time in a scene's root frame: positions (m) and, for an object the
hand turns, orientations (roll pitch yaw, deg), sampled at `RATE` (the demonstrator's pose rate)
and `resampled` at whatever rate a consumer records (the feature files' 25 Hz). The demonstrator
moves the simulator's objects along them for the camera; the planner and the thesis's synthetic
sets compute their features (mm, % painted, the angle the camera sees, the block features) from
the same paths, so what is shown and what is written agree.

Each repetition differs as a person's do: its duration, where it is done (a few cm), a smooth but
uneven speed profile, and a small physiological tremor (~1 mm, 8–12 Hz) of what the hand holds. A
bad repetition does the wrong thing, as the thesis's incorrect demonstrations. Each action takes
where it happens as arguments (defaults: the demos scene, modules/demonstrator/scenes/demos.yaml,
where TEO's left arm reaches and the head camera sees, so what TEO is shown it can redo):

- clean:  the marker once round a circle of 30 cm diameter in the frontal plane, about `centre`;
          bad: a smaller half circle;
- move:   the marker carried 30 cm away from the robot through `centre` and put down; bad: carried up;
- paint:  the marker pressed on each square of `wall` in `order`, one square per beat, lifted off
          between squares so only those squares are painted; bad: the reverse order, stopped halfway;
- rotate: the bar turned in place at `at` about the head camera's optical axis, 70–95°
          counter-clockwise as the camera sees it; bad: turned a little the other way;
- blocks: the green block brought next to the red one on `table`, from each of the table's sides
          in turn, as the thesis's person did (ch. 7.1); bad: the red block is pushed away and the
          green one wanders.

A demonstrator showing several actions puts away what the current one does not use (`AWAY`).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from shared.scene import PaintWall, WallSpec

RATE = 50.0                               # Hz: the paths' own rate, how often the demonstrator sends a pose
HAND = np.array([0.66, 0.2, 0.42])        # where CLEAN and MOVE happen in the demos scene (m)
SPREAD = np.array([0.01, 0.015, 0.015])   # how far from its place a repetition may be done (m, each way)
BAR = np.array([0.66, -0.2, 0.42])        # where the bar is turned: the right arm's mirror of HAND
VIEW_PITCH = 25.0                         # the demos scene's camera tilt (deg) at TEO's zero pose
CAMERA = np.array([-0.044, 0.0, 0.720])   # the demos scene's head camera at TEO's zero pose (m)
# The patch PAINT is done on: 20 cm square, below and left of the CLEAN circle (seen from TEO), so the
# two hand-held actions happen at places of their own as a person cleans in the air and paints a
# wall; still within TEO's left arm's reach and the head camera's view.
PATCH = WallSpec(origin=(0.66, 0.26, 0.16), rows=2, cols=2, square=0.1, paint_radius=0.04)
AWAY = np.array([0.3, 0.0, -0.5])         # put down below the head camera's view (m)
# The generalization period (s) recognition (thesis 7.2) uses on these actions: a PAINT press lasts
# a quarter of a beat (0.5 s in 8 s, 0.19 s in 3 s), and 1 s intervals average it away, so the
# generalized PAINT and CLEAN differ from their own repetitions as much as from each other.
RECOGNITION_PERIOD = 0.25


@dataclass(frozen=True)
class Table:
    """Where the block task happens: the red block's place, how far from it the green one starts
    (m), how near it is put (centres, m), and the sides it comes from (deg about the vertical, 0
    along +x): `turns` sides evenly round, in turn, the first within `sides`."""
    red: tuple[float, float, float]
    reach: tuple[float, float]
    touch: float
    sides: tuple[float, float]
    turns: int = 1


# The demos scene: the green block from the four diagonals in turn, so its x and y and the signed
# differences change from one repetition to the next while |x1-x2|, |y1-y2| and the distance do
# not (thesis 7.1), all within the head camera's view of the table.
TABLE = Table(red=(0.64, 0.04, 0.2), reach=(0.2, 0.24), touch=0.09, sides=(30.0, 60.0), turns=4)


@dataclass(frozen=True)
class Demonstration:
    """Poses over time: `paths[object]` is (T, 3) metres at times `t` (s, from 0); `rpy[object]`
    is (T, 3) roll pitch yaw (deg, fixed axes x y z) for the objects the hand turns."""
    action: str
    t: np.ndarray
    paths: dict[str, np.ndarray]
    bad: bool
    rpy: dict[str, np.ndarray] = field(default_factory=dict)

    def resampled(self, rate: float) -> Demonstration:
        """The same motion sampled at `rate` Hz from 0 (positions linearly, orientations by slerp)."""
        t = np.minimum(np.arange(int(self.t[-1] * rate + 1e-6) + 1) / rate, self.t[-1])
        paths = {k: np.column_stack([np.interp(t, self.t, p[:, i]) for i in range(3)]) for k, p in self.paths.items()}
        rpy = {k: Slerp(self.t, Rotation.from_euler("xyz", r, degrees=True))(t).as_euler("xyz", degrees=True)
               for k, r in self.rpy.items()}
        return Demonstration(self.action, t, paths, self.bad, rpy)


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _samples(duration: float, rng: np.random.Generator) -> int:
    """How many samples a repetition of about `duration` s takes; a person's vary by ±20 %."""
    return max(int(duration * rng.uniform(0.8, 1.2) * RATE), 10)


def _progress(n: int, rng: np.random.Generator) -> np.ndarray:
    """0 → 1 over n samples: minimum-jerk, warped so the speed peaks earlier or later each time."""
    return _min_jerk(np.linspace(0.0, 1.0, n) ** rng.uniform(0.93, 1.07))


def _place(centre: Sequence[float], rng: np.random.Generator) -> np.ndarray:
    return np.asarray(centre, float) + rng.uniform(-1, 1, 3) * SPREAD


def _tremor(n: int, rng: np.random.Generator, amplitude: float = 0.001) -> np.ndarray:
    t = np.arange(n)[:, None] / RATE
    freq, phase = rng.uniform(8.0, 12.0, 3), rng.uniform(0, 2 * np.pi, 3)
    return amplitude * np.sin(2 * np.pi * freq * t + phase)


def _held(action: str, paths: dict[str, np.ndarray], rng: np.random.Generator, bad: bool,
          rpy: dict[str, np.ndarray] | None = None) -> Demonstration:
    """The hand trembles; an object left on the table does not."""
    rpy = rpy or {}
    n = len(next(iter(paths.values())))
    paths = {k: p + _tremor(n, rng) if k in rpy or np.ptp(p, axis=0).max() > 0.005 else p for k, p in paths.items()}
    return Demonstration(action, np.arange(n) / RATE, paths, bad, rpy)


def clean(rng: np.random.Generator, bad: bool = False, duration: float = 5.0,
          centre: Sequence[float] = HAND) -> Demonstration:
    """Once round a 30 cm circle from the top, towards +y, orientation kept (ch. 7.3.1)."""
    n = _samples(duration, rng)
    s = _progress(n, rng)
    here = _place(centre, rng)
    radius = 0.15 * rng.uniform(0.95, 1.05) * (0.4 if bad else 1.0)
    turn = s * 2 * np.pi * (0.5 if bad else 1.0) + rng.uniform(-0.2, 0.2)
    return _held("clean", {"marker": here + radius * np.stack([np.zeros(n), np.sin(turn), np.cos(turn)], axis=1)},
                 rng, bad)


def move(rng: np.random.Generator, bad: bool = False, duration: float = 5.0,
         centre: Sequence[float] = HAND) -> Demonstration:
    """Carried 30 cm away from the robot (+x: it looks smaller to the camera), lifted a little on the
    way, and put down."""
    n = _samples(duration, rng)
    s = _progress(n, rng)[:, None]
    here = _place(centre, rng)
    start = here - [0.15, 0, 0]
    end = here + ([-0.1, 0, 0.2] if bad else [0.15, 0, 0])
    return _held("move", {"marker": start + s * (end - start) + 0.04 * np.sin(np.pi * s) * [0, 0, 1]}, rng, bad)


def paint(rng: np.random.Generator, bad: bool = False, duration: float = 5.0, wall: WallSpec = PATCH,
          order: Sequence[int] | None = None) -> Demonstration:
    """`duration` is cut into one beat per square of `order` (default: row by row, each row the other
    way); a person keeps the beat within ±5 %.

    The recording starts on the first square; square k turns painted a little (~1 % of a beat)
    after beat k starts: the marker presses from twice the paint radius off the wall onto the
    square's centre, so it reaches the radius at mid-press, and the interval means of a
    generalization with one interval per beat are whole numbers of squares.
    """
    centres = PaintWall(wall).centres
    if order is None:
        order = [r * wall.cols + (c if r % 2 == 0 else wall.cols - 1 - c)
                 for r in range(wall.rows) for c in range(wall.cols)]
    n = len(order)
    length = max(duration * rng.uniform(0.95, 1.05), 10 / RATE)
    beat = length / n
    when = (np.arange(n) + rng.uniform(0.005, 0.015, n)) * beat
    when[0] = 0.0
    sequence = list(order) if not bad else list(order[::-1][: n // 2])
    off = np.array([2 * wall.paint_radius, 0.0, 0.0])            # the wall faces −x
    keys: list[tuple[float, np.ndarray]] = [(0.0, centres[sequence[0]] if sequence else centres[order[0]] - off)]
    for k, square in enumerate(sequence):
        on = centres[square]
        if k:
            keys += [(when[k] - 0.125 * beat, on - off), (when[k] + 0.125 * beat, on)]
        keys += [(when[k] + 0.375 * beat, on), (when[k] + 0.625 * beat, on - off)]
    keys.append((length, keys[-1][1]))
    return _held("paint", {"marker": _via(keys, np.arange(int(length * RATE) + 1) / RATE)}, rng, bad)


def _via(keys: list[tuple[float, np.ndarray]], t: np.ndarray) -> np.ndarray:
    """Positions at `t` moving minimum-jerk from each key (time, position) to the next."""
    times, points = np.array([k[0] for k in keys]), np.array([k[1] for k in keys])
    segment = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    u = _min_jerk(np.clip((t - times[segment]) / (times[segment + 1] - times[segment]), 0.0, 1.0))[:, None]
    return points[segment] + u * (points[segment + 1] - points[segment])


def rotate(rng: np.random.Generator, bad: bool = False, duration: float = 5.0, at: Sequence[float] = BAR,
           pitch_deg: float = VIEW_PITCH) -> Demonstration:
    """Turned in place about the camera's axis (its tilt `pitch_deg`), from −40…−30° as seen."""
    n = _samples(duration, rng)
    s = _progress(n, rng)
    start = rng.uniform(-40, -30)
    turn = -rng.uniform(10, 25) if bad else rng.uniform(70, 95)
    angle = start + s * turn + _tremor(n, rng, amplitude=0.3)[:, 0]        # the wrist trembles too (deg)
    return _held("rotate", {"bar": np.repeat(_place(at, rng)[None], n, axis=0)}, rng, bad,
                 {"bar": turned_about_view(angle, pitch_deg)})


def blocks(rng: np.random.Generator, bad: bool = False, duration: float = 5.0, table: Table = TABLE,
           side: float | None = None, turn: int = 0) -> Demonstration:
    """The green block from `side` (deg; default: the table's `turn`-th side) to the red one."""
    n = _samples(duration, rng)
    s = _progress(n, rng)[:, None]
    red = np.asarray(table.red) + rng.normal(0, 0.003, 3) * [1, 1, 0]
    a = np.radians(rng.uniform(*table.sides) + 360.0 * turn / table.turns if side is None else side)
    towards = np.array([np.cos(a), np.sin(a), 0.0])
    start = red + rng.uniform(*table.reach) * towards
    if not bad:
        return _held("blocks", {"red": np.repeat(red[None], n, axis=0),
                                "green": start + s * (red + table.touch * towards - start)}, rng, bad)
    push = np.radians(rng.uniform(22.5, 67.5))                    # the red block is pushed away instead
    red_path = red + s * rng.uniform(*table.reach) * np.array([np.cos(push), np.sin(push), 0.0])
    t = np.arange(n)[:, None] / RATE
    freq, phase = rng.uniform(0.1, 0.4, 2), rng.uniform(0, 2 * np.pi, 2)
    wander = 0.375 * np.mean(table.reach) * np.sin(2 * np.pi * freq * t + phase)   # and the green one wanders
    return _held("blocks", {"red": red_path, "green": (start + red) / 2 + np.column_stack([wander, np.zeros(n)])},
                 rng, bad)


SCRIPTS: dict[str, Callable[..., Demonstration]] = {"clean": clean, "move": move, "paint": paint,
                                                    "rotate": rotate, "blocks": blocks}
ACTIONS = tuple(SCRIPTS)


def demonstration(action: str, rng: np.random.Generator, bad: bool = False, duration: float = 5.0,
                  **where: object) -> Demonstration:
    """One repetition of `action`; `duration` is the mean, each repetition varies about it."""
    if action not in SCRIPTS:
        raise ValueError(f"unknown action {action!r}; actions: {', '.join(ACTIONS)}")
    return SCRIPTS[action](rng, bad=bad, duration=duration, **where)


def demonstrations(action: str, count: int, rng: np.random.Generator, bad: int = 0, duration: float = 5.0,
                   **where: object) -> list[Demonstration]:
    """`count` repetitions of `action`, the last `bad` of them done wrong; the block task's each from
    the next of its table's sides."""
    demos = []
    for k in range(count):
        turn = {"turn": k} if action == "blocks" else {}
        demos.append(demonstration(action, rng, k >= count - bad, duration, **where, **turn))
    return demos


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


def seen_angle(rpy_deg: np.ndarray, pitch_deg: float = VIEW_PITCH) -> np.ndarray:
    """The angle (deg) the camera sees an object turned to: `turned_about_view`'s inverse."""
    facing = Rotation.from_euler("y", pitch_deg, degrees=True)
    turns = Rotation.from_euler("xyz", rpy_deg, degrees=True) * facing.inv()
    return -np.degrees(turns.as_rotvec() @ view_axis(pitch_deg))
