"""Tracker configuration files (YAML): the camera, the objects to segment, surfaces, derived features.

Everything is checked when the file is loaded, so an impossible HSV range or a derived feature
naming an unknown object fails at start with the file, line and field, not as a silent zero.

    camera: {width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5, depth: true}
    extrinsics: [[0, 0, 1, -0.044], [-1, 0, 0, 0], [0, -1, 0, 0.72], [0, 0, 0, 1]]  # root ← optical, m
    objects:
      - name: marker
        colour: {hsv: [{lo: [20, 150, 150], hi: [35, 255, 255]}]}
        depth_offset: 17.7        # mm from the seen surface to the object's centre
        features: [X, Y, Z]       # publish only these (all by default)
      - name: red
        colour: {algorithm: redMinusGreen, threshold: 55}
    surfaces:
      - {name: wall, region: [[0, 0], [639, 0], [639, 479], [0, 479]],
         bare: {hsv: [...]}, paint: {hsv: [...]}}
    derived:
      - name: blocks
        features:
          - {name: x1-x2, op: diff, a: red.X, b: green.X}
          - {name: dist, op: distance, a: red, b: green}

Feature names and the unit strings they are published with (no spaces: the recorder writes
them into `info.log` as one space-separated line):

| feature | unit | meaning |
|---|---|---|
| `X` `Y` `Z` | `mm` | 3-D centroid, robot root frame (the planner's names); only with `depth: true` |
| `u` `v` | `px` | pixel centroid |
| `bx` `by` `bw` `bh` | `px` | bounding box: corner, width, height |
| `area` | `px2` | pixels in the blob |
| `hue` `hue_spread` | `hue` | circular mean and standard deviation of OpenCV hue (180 a circle, 2° a step) |
| `saturation` `value` | `1/255` | mean OpenCV saturation and value, 0–255 |
| `angle` | `deg` | major axis, counter-clockwise on screen from +u, in (−90, 90] |
| `painted` | `%` | a surface's painted share |

Derived `value`, `diff` and `absdiff` have the unit of their operands (which must agree);
`distance` is `mm`. Lower-case `x y z` (in `features` and in `object.x`) are read as `X Y Z`,
so older configs still load; what is published is always `X Y Z`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from shared.bus import validate_chunk
from shared.camera import Intrinsics
from shared.yamlfile import Spec, YamlFileError, read_yaml, validate

BLOB_FEATURES = (("u", "px"), ("v", "px"), ("area", "px2"), ("hue", "hue"), ("hue_spread", "hue"),
                 ("saturation", "1/255"), ("value", "1/255"), ("angle", "deg"),
                 ("bx", "px"), ("by", "px"), ("bw", "px"), ("bh", "px"))
XYZ = (("X", "mm"), ("Y", "mm"), ("Z", "mm"))
DISTANCE_UNIT = "mm"


def _published(name: str) -> str:
    """The published name of a feature: the planner's `X Y Z` for the older lower-case `x y z`."""
    return name.upper() if name in ("x", "y", "z") else name

Triple = tuple[int, int, int]
Name = Annotated[str, Field(min_length=1)]


class ConfigError(YamlFileError):
    """A tracker config that cannot be used; each line of the message names the file, line and field."""


class HSVRange(Spec):
    """Inclusive OpenCV HSV bounds: H in 0..180, S and V in 0..255."""
    lo: Triple
    hi: Triple

    @model_validator(mode="after")
    def _bounds(self) -> "HSVRange":
        top = (180, 255, 255)
        for ch, lo, hi, mx in zip("HSV", self.lo, self.hi, top):
            if not 0 <= lo <= hi <= mx:
                raise ValueError(f"{ch} range [{lo}, {hi}] must satisfy 0 <= lo <= hi <= {mx} "
                                 f"(split a red hue range that wraps round 180 into two ranges)")
        return self


class ColourSpec(Spec):
    """What counts as the colour: HSV ranges (any of them), or one of the lab's ColorRegionDetector
    algorithms: an RGB channel minus another, above `threshold`."""
    algorithm: Literal["hsv", "redMinusGreen", "redMinusBlue", "greenMinusRed", "greenMinusBlue",
                       "blueMinusRed", "blueMinusGreen"] = "hsv"
    hsv: tuple[HSVRange, ...] = ()
    threshold: int = Field(55, ge=0, le=255)

    @model_validator(mode="after")
    def _one_rule(self) -> "ColourSpec":
        if self.algorithm == "hsv" and not self.hsv:
            raise ValueError("algorithm hsv needs at least one range in `hsv`")
        if self.algorithm != "hsv" and self.hsv:
            raise ValueError(f"algorithm {self.algorithm} uses `threshold`, not `hsv` ranges")
        return self


class ObjectSpec(Spec):
    name: Name
    colour: ColourSpec
    open: int = Field(3, ge=0, le=31)       # morphological opening kernel (px): removes specks
    close: int = Field(3, ge=0, le=31)      # closing kernel (px): fills holes
    min_area: int = Field(20, ge=1)         # px; smaller blobs are noise
    blobs: int = Field(1, ge=1, le=16)      # the N largest; published as <name>-0 … <name>-(N-1)
    merge: bool = False                     # all pixels of the colour as one region (paint cut in pieces)
    depth_offset: float = Field(0.0, ge=0)  # mm from the seen surface to the centre, along the ray
    features: tuple[str, ...] | None = None

    @field_validator("name")
    @classmethod
    def _chunk(cls, v: str) -> str:
        return validate_chunk(v, "object name")

    @field_validator("features")
    @classmethod
    def _canonical(cls, v: tuple[str, ...] | None) -> tuple[str, ...] | None:
        if v is None:
            return v
        names = tuple(map(_published, v))
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"feature(s) {twice} listed twice (x y z are X Y Z)")
        return names

    @model_validator(mode="after")
    def _one_merged_region(self) -> "ObjectSpec":
        if self.merge and self.blobs != 1:
            raise ValueError("merge makes one region of the colour: it cannot go with blobs > 1")
        return self


class SurfaceSpec(Spec):
    """A surface whose painted share is a feature: paint / (paint + bare) pixels inside `region`."""
    name: Name
    bare: ColourSpec
    paint: ColourSpec
    region: tuple[tuple[int, int], ...] | None = None   # polygon (u, v) px; the whole image if absent
    min_area: int = Field(50, ge=1)

    @field_validator("name")
    @classmethod
    def _chunk(cls, v: str) -> str:
        return validate_chunk(v, "surface name")

    @field_validator("region")
    @classmethod
    def _polygon(cls, v: tuple[tuple[int, int], ...] | None) -> tuple[tuple[int, int], ...] | None:
        if v is not None and len(v) < 3:
            raise ValueError("a region polygon needs at least 3 (u, v) points")
        return v


class DerivedFeature(Spec):
    """value: a; diff: a − b; absdiff: |a − b| (a, b as `object.feature`); distance: between
    objects a and b (their X Y Z)."""
    name: Name
    op: Literal["value", "diff", "absdiff", "distance"]
    a: str
    b: str | None = None

    @field_validator("a", "b")
    @classmethod
    def _canonical(cls, v: str | None) -> str | None:
        if v is None:
            return v
        obj, dot, feature = v.partition(".")
        return f"{obj}{dot}{_published(feature)}"

    @model_validator(mode="after")
    def _operands(self) -> "DerivedFeature":
        if (self.op == "value") != (self.b is None):
            raise ValueError(f"op {self.op} takes {'one operand (a)' if self.op == 'value' else 'a and b'}")
        return self


class DerivedSpec(Spec):
    name: Name
    features: tuple[DerivedFeature, ...] = Field(min_length=1)

    @field_validator("name")
    @classmethod
    def _chunk(cls, v: str) -> str:
        return validate_chunk(v, "derived group name")


class CameraSpec(Intrinsics):
    depth: bool = True                      # frames come with a registered depth image (mm)


class TrackerConfig(Spec):
    camera: CameraSpec = CameraSpec()
    extrinsics: tuple[tuple[float, float, float, float], ...] | None = None
    objects: tuple[ObjectSpec, ...] = ()
    surfaces: tuple[SurfaceSpec, ...] = ()
    derived: tuple[DerivedSpec, ...] = ()

    @field_validator("extrinsics")
    @classmethod
    def _rigid(cls, v):
        if v is None:
            return v
        m = np.array(v, float)
        if m.shape != (4, 4) or not np.allclose(m[3], [0, 0, 0, 1]) \
                or not np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-6):
            raise ValueError("extrinsics must be a 4×4 rigid transform (root ← optical frame, metres)")
        return v

    @model_validator(mode="after")
    def _references(self) -> "TrackerConfig":
        names = [n for o in self.objects for n in self.published(o)] + [s.name for s in self.surfaces] \
            + [d.name for d in self.derived]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"names must be unique across objects, surfaces and derived groups: {dup}")
        if not (self.objects or self.surfaces):
            raise ValueError("nothing to track: give `objects` or `surfaces`")
        every = self.all_features()
        depth = "" if self.camera.depth else " (X Y Z need camera.depth: true)"
        for o in self.objects:
            unknown = [f for f in o.features or () if f not in every]
            if unknown:
                raise ValueError(f"object {o.name}: unknown feature(s) {unknown}; choose from {list(every)}{depth}")
        available = {o.name: set(every) for o in self.objects if o.blobs == 1}
        for group in self.derived:
            for f in group.features:
                for ref in (f.a, f.b):
                    if ref is None:
                        continue
                    if f.op == "distance":
                        ok = ref in available and {n for n, _ in XYZ} <= available[ref]
                        need = "an object (blobs: 1) with X Y Z"
                    else:
                        obj, _, feat = ref.partition(".")
                        ok = feat in available.get(obj, ())
                        need = "object.feature of an object with blobs: 1"
                    if not ok:
                        raise ValueError(f"derived {group.name}.{f.name}: {ref!r} is not {need}")
                units = (self.unit_of(f.a), self.unit_of(f.b)) if f.op in ("diff", "absdiff") else ()
                if units and units[0] != units[1]:
                    raise ValueError(f"derived {group.name}.{f.name}: {f.a} and {f.b} have different units "
                                     f"({units[0]} and {units[1]})")
        return self

    def unit_of(self, ref: str) -> str:
        """The unit of `object.feature`."""
        return self._table()[ref.partition(".")[2]]

    def derived_unit(self, f: DerivedFeature) -> str:
        """A derived feature's unit: mm for a distance, else its operands' (checked to agree)."""
        return DISTANCE_UNIT if f.op == "distance" else self.unit_of(f.a)

    def _table(self) -> dict[str, str]:
        return dict(BLOB_FEATURES[:2] + (XYZ if self.camera.depth else ()) + BLOB_FEATURES[2:])

    def all_features(self) -> tuple[str, ...]:
        """Every feature a blob can have with this camera (X Y Z only with depth)."""
        return tuple(self._table())

    def feature_names(self, obj: ObjectSpec) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(names, units) an object publishes, in its `features` order (all by default)."""
        table = self._table()
        names = tuple(obj.features) if obj.features is not None else tuple(table)
        return names, tuple(table[n] for n in names)

    def derived_names(self, group: DerivedSpec) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(names, units) a derived group publishes."""
        return tuple(f.name for f in group.features), tuple(map(self.derived_unit, group.features))

    @staticmethod
    def published(obj: ObjectSpec) -> list[str]:
        """The names an object's observations carry: itself, or one per blob."""
        return [obj.name] if obj.blobs == 1 else [f"{obj.name}-{k}" for k in range(obj.blobs)]


def load_config(path: str | Path) -> TrackerConfig:
    """Reads a tracker config; every problem is reported with its file, line and field."""
    path = Path(path)
    doc = read_yaml(path, ConfigError)
    return validate(TrackerConfig, doc if doc is not None else {}, path, ConfigError)
