"""Scene files (YAML) and the paint wall of the thesis's PAINT experiment.

A scene names the robot, an optional 4×4 paint wall, coloured objects (the marker held in a
hand, the red and green blocks) and the head camera. Every position is in the robot's root
frame (metres); colours are RGB 0–255 and chosen saturated so a colour tracker can segment them.
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator

from shared.camera import Intrinsics
from shared.yamlfile import Spec, YamlFileError, read_yaml, validate

SCENES_DIR = Path(__file__).resolve().parents[1] / "apps" / "scenes"

Vec3 = tuple[float, float, float]
Colour = tuple[Annotated[int, Field(ge=0, le=255)], Annotated[int, Field(ge=0, le=255)],
               Annotated[int, Field(ge=0, le=255)]]


class SceneError(YamlFileError):
    """A scene file that cannot be used; the message names the file, line and field."""


class WallSpec(Spec):
    """A grid of squares in a vertical plane facing the robot (normal along root −x)."""
    origin: Vec3 = (0.6, -0.8, 0.32)       # centre of square 0 (bottom row, first column)
    rows: int = Field(4, ge=1)             # along +z
    cols: int = Field(4, ge=1)             # along +y
    square: float = Field(0.2, gt=0)       # side and pitch, m
    paint_radius: float = Field(0.12, gt=0)
    thickness: float = Field(0.01, gt=0)
    colour: Colour = (200, 200, 200)
    painted_colour: Colour = (0, 0, 255)


class ObjectSpec(Spec):
    name: str
    shape: Literal["box", "sphere", "cylinder"]
    size: tuple[float, ...]                # box: x y z; sphere: radius; cylinder: radius height
    colour: Colour
    position: Vec3 = (0.0, 0.0, 0.0)
    attached_to: str | None = None         # a part name: held in that hand
    grip: Vec3 = (0.0, 0.0, 0.0)           # where it is held: offset from the tool point, tool frame

    @field_validator("size")
    @classmethod
    def _size(cls, v: tuple[float, ...], info) -> tuple[float, ...]:
        want = {"box": 3, "sphere": 1, "cylinder": 2}[info.data.get("shape", "box")]
        if len(v) != want or not all(np.isfinite(x) and x > 0 for x in v):
            raise ValueError(f"needs {want} positive sizes for a {info.data.get('shape')}")
        return v


class CameraSpec(Intrinsics):
    """Xtion-like RGB-D camera: on the head at the robot body `frame` (its optical frame, as the
    robot file places it), or at `position` (a camera standing in the room, or the head of a robot
    without a camera frame) looking along root +x. Either is then panned by `yaw_deg` and tilted by
    `pitch_deg`, as a pan-tilt neck turns it, so a scene can aim the camera at its working area."""
    frame: str = "xtion"
    position: Vec3 | None = None
    yaw_deg: float = Field(0.0, ge=-90, le=90)     # pan to the robot's left (about root z, up)
    pitch_deg: float = Field(0.0, ge=-90, le=90)   # then tilt down (about the panned optical x)
    near: float = Field(0.4, gt=0)         # clip planes of the Xtion, m
    far: float = Field(4.5, gt=0)
    rate: float = Field(30.0, gt=0)        # Hz
    background: Colour = (30, 30, 30)


class SceneSpec(Spec):
    robot: str = "teo"
    wall: WallSpec | None = None
    objects: tuple[ObjectSpec, ...] = ()
    camera: CameraSpec = CameraSpec()

    @field_validator("objects")
    @classmethod
    def _unique(cls, v: tuple[ObjectSpec, ...]) -> tuple[ObjectSpec, ...]:
        names = [o.name for o in v]
        if len(set(names)) != len(names) or "wall" in names:
            raise ValueError(f"object names must be unique and not 'wall': {names}")
        return v


def load_scene(source: str | Path) -> SceneSpec:
    """Reads a scene by name (apps/scenes/<name>.yaml) or path; errors name file, line and field."""
    path = Path(source)
    if not path.suffix:
        path = SCENES_DIR / f"{source}.yaml"
    tree = read_yaml(path, SceneError)
    return validate(SceneSpec, tree if tree is not None else {}, path, SceneError, item_key="name")


class PaintWall:
    """Which squares are painted and in which order; a square turns painted once, when a painting
    point (a tool point or a held object) comes within `paint_radius` of its centre.

    Square i sits at row i // cols (from the bottom) and column i % cols (towards +y).
    """

    def __init__(self, spec: WallSpec) -> None:
        self.spec = spec
        r, c = np.divmod(np.arange(spec.rows * spec.cols), spec.cols)
        self.centres = np.asarray(spec.origin) + np.stack(
            [np.zeros(r.size), c * spec.square, r * spec.square], axis=1)
        x0, y0, z0 = spec.origin
        self._ys, self._zs = y0 + np.arange(spec.cols) * spec.square, z0 + np.arange(spec.rows) * spec.square
        self._x0, self._r2 = x0, spec.paint_radius ** 2
        self.reset()

    def reset(self) -> None:
        self.order: list[int] = []

    @property
    def painted(self) -> np.ndarray:
        mask = np.zeros(len(self.centres), bool)
        mask[self.order] = True
        return mask

    @property
    def percent(self) -> float:
        return 100.0 * len(self.order) / len(self.centres)

    def paint_path(self, path: np.ndarray) -> np.ndarray:
        """Paints along `path` (T, K, 3): K painting points at each of T instants.

        Returns the painted % after each instant; squares reached at the same instant are
        ordered by distance. Rollouts (through `paint_batch`) and the live world both call this
        rule, so they agree.
        """
        path = np.asarray(path, float)
        percent, (self.order,) = self.paint_batch(path.reshape(1, len(path), -1, 3))
        return percent[0]

    def paint_batch(self, paths: np.ndarray, still: np.ndarray | None = None) -> tuple[np.ndarray, list[list[int]]]:
        """Paints B copies of this wall, each from its present state, along `paths` (B, T, K, 3),
        with `still` painting points (F, 3) present at every instant; the wall itself is unchanged.

        Returns the painted % (B, T) and per copy its order: this wall's, then the new squares.
        The copies are done in chunks so the (b, t, k, square) distances stay within a few MB.
        """
        paths = np.asarray(paths, float)
        B, T = paths.shape[:2]
        paths = paths.reshape(B, T, -1, 3)
        S = len(self.centres)
        still_d2 = np.full(S, np.inf) if still is None or not len(still) else \
            self._squared_distances(np.asarray(still, float).reshape(-1, 3)).min(axis=0)
        chunk = max(1, 2**18 // (T * paths.shape[2] * S))
        percent, orders = np.empty((B, T)), []
        for c in range(0, B, chunk):
            d2 = np.minimum(self._squared_distances(paths[c:c + chunk]).min(axis=2), still_d2)
            percent[c:c + chunk] = self._first_reached(d2, orders)
        return percent, orders

    def _squared_distances(self, p: np.ndarray) -> np.ndarray:
        """(..., S) squared distances of points (..., 3) to the centres. The grid is separable, so
        this costs one term per row and per column, not one 3-vector per square."""
        dx = (p[..., 0] - self._x0) ** 2
        dy = (p[..., 1, None] - self._ys) ** 2                               # (..., cols)
        dz = (p[..., 2, None] - self._zs) ** 2                               # (..., rows)
        return (dx[..., None, None] + dy[..., None, :] + dz[..., :, None]).reshape(*p.shape[:-1], -1)

    def _first_reached(self, d2: np.ndarray, orders: list[list[int]]) -> np.ndarray:
        """From squared distances (b, T, S): appends each copy's order to `orders`, returns % (b, T)."""
        n, T, S = d2.shape
        within = d2 <= self._r2
        within[:, :, self.order] = False
        b, s = np.nonzero(within.any(axis=1))
        t = within.argmax(axis=1)[b, s]                       # the instant each new square is reached
        by = np.lexsort((d2[b, t, s], t, b))                   # per copy, by instant, then distance
        b, s, t = b[by], s[by], t[by]
        ends = np.cumsum(np.bincount(b, minlength=n))[:-1]
        orders.extend(self.order + part.tolist() for part in np.split(s, ends))
        new = np.bincount(b * T + t, minlength=n * T).reshape(n, T)
        return 100.0 * (len(self.order) + np.cumsum(new, axis=1)) / S
