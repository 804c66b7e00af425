"""Scene files (YAML) and the paint wall of the thesis's PAINT experiment.

A scene names the robot, an optional 4×4 paint wall, coloured objects (the marker held in a
hand, the red and green blocks) and the head camera. Every position is in the robot's root
frame (metres); colours are RGB 0–255 and chosen saturated so a colour tracker can segment them.
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedBase
from ruamel.yaml.error import YAMLError

SCENES_DIR = Path(__file__).resolve().parents[2] / "apps" / "scenes"

Vec3 = tuple[float, float, float]
Colour = tuple[Annotated[int, Field(ge=0, le=255)], Annotated[int, Field(ge=0, le=255)],
               Annotated[int, Field(ge=0, le=255)]]


class SceneError(ValueError):
    """A scene file that cannot be used; the message names the file, line and field."""


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class WallSpec(_Spec):
    """A grid of squares in a vertical plane facing the robot (normal along root −x)."""
    origin: Vec3 = (0.6, -0.8, 0.32)       # centre of square 0 (bottom row, first column)
    rows: int = Field(4, ge=1)             # along +z
    cols: int = Field(4, ge=1)             # along +y
    square: float = Field(0.2, gt=0)       # side and pitch, m
    paint_radius: float = Field(0.12, gt=0)
    thickness: float = Field(0.01, gt=0)
    colour: Colour = (200, 200, 200)
    painted_colour: Colour = (0, 0, 255)


class ObjectSpec(_Spec):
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


class CameraSpec(_Spec):
    """Xtion-like RGB-D camera on the head: at the robot body `frame` (its optical frame, as the
    robot file places it), or, for a robot without one, at `position` looking along root +x."""
    frame: str = "xtion"
    position: Vec3 | None = None
    pitch_deg: float = Field(0.0, ge=-90, le=90)   # extra tilt down, e.g. a nodding neck
    width: int = Field(640, gt=0)
    height: int = Field(480, gt=0)
    fx: float = Field(525.0, gt=0)
    fy: float = Field(525.0, gt=0)
    cx: float = 319.5
    cy: float = 239.5
    near: float = Field(0.4, gt=0)         # clip planes of the Xtion, m
    far: float = Field(4.5, gt=0)
    rate: float = Field(30.0, gt=0)        # Hz
    background: Colour = (30, 30, 30)


class SceneSpec(_Spec):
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


def _line_of(doc: object, loc: tuple) -> int | None:
    """1-based line of the deepest YAML node on `loc` that ruamel kept a position for."""
    line = None
    node = doc
    for key in loc:
        if not isinstance(node, CommentedBase):
            break
        try:
            line = (node.lc.key(key) if isinstance(node, dict) else node.lc.item(key))[0] + 1
            node = node[key]
        except (KeyError, IndexError, TypeError):
            break
    return line


def load_scene(source: str | Path) -> SceneSpec:
    """Reads a scene by name (apps/scenes/<name>.yaml) or path; errors name file, line and field."""
    path = Path(source)
    if not path.suffix:
        path = SCENES_DIR / f"{source}.yaml"
    try:
        doc = YAML(typ="rt").load(path.read_text())
    except OSError as e:
        raise SceneError(f"{path}: cannot read scene: {e.strerror}") from None
    except YAMLError as e:
        raise SceneError(f"{path}: not valid YAML: {e}") from None
    try:
        return SceneSpec.model_validate(doc if doc is not None else {})
    except ValidationError as e:
        first = e.errors()[0]
        where = ".".join(str(k) for k in first["loc"]) or "(top level)"
        line = _line_of(doc, first["loc"])
        raise SceneError(f"{path}:{line if line else '?'}: {where}: {first['msg']}") from None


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
        ordered by distance. Rollouts and the live world both call this, so they agree.
        """
        path = np.asarray(path, float).reshape(len(path), -1, 3)
        dist = np.linalg.norm(path[:, :, None, :] - self.centres, axis=-1).min(axis=1)  # (T, S)
        within = dist <= self.spec.paint_radius
        within[:, self.order] = False
        reached = within.any(axis=0)
        first = np.where(reached, within.argmax(axis=0), len(path))
        new = np.flatnonzero(reached)
        new = new[np.lexsort((dist[first[new], new], first[new]))]
        before = len(self.order)
        self.order.extend(int(i) for i in new)
        counts = before + np.searchsorted(np.sort(first[new]), np.arange(len(path)), side="right")
        return 100.0 * counts / len(self.centres)
