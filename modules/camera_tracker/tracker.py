"""Colour-region tracking (thesis ch. 4, 7.1–7.2): a frame in, named object features out, no I/O.

Per object: a colour mask (HSV ranges, or the lab's channel differences such as red minus
green), morphological opening and closing, the largest blob (or the N largest) by outer
contour, then its pixel centroid, area, mean H S V (hue as a circular mean, with its circular
spread: red straddles 0/180), orientation from second moments, bounding box and — with depth —
its 3-D centroid X Y Z in mm, back-projected with the intrinsics at the blob's median depth and
moved into the robot's root frame by the extrinsics. Surfaces give the painted
share of a region; derived groups combine objects (differences, distances) as in the block task.
An object that is not seen comes out `valid=False` with NaN values, never zeros.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .config import ColourSpec, ObjectSpec, SurfaceSpec, TrackerConfig

_CHANNEL = {"red": 0, "green": 1, "blue": 2}
HUE_CIRCLE = 180                                         # OpenCV's 8-bit hue: 0..179, 2° a step
_HUE_PHASE = np.exp(2j * np.pi * np.arange(HUE_CIRCLE) / HUE_CIRCLE)


class FrameError(ValueError):
    """A frame the tracker cannot use (wrong size, dtype or channels); names what is wrong."""


@dataclass(frozen=True)
class Observation:
    """Features of one tracked thing in one frame; `values` are NaN when `valid` is False."""
    name: str
    names: tuple[str, ...]
    units: tuple[str, ...]
    values: np.ndarray
    valid: bool

    def __post_init__(self) -> None:
        if not len(self.names) == len(self.units) == self.values.size:   # what cgda.Features promises
            raise ValueError(f"{self.name}: {len(self.names)} names, {len(self.units)} units, "
                             f"{self.values.size} values")

    def as_dict(self) -> dict[str, float]:
        return dict(zip(self.names, self.values.tolist()))


@dataclass(frozen=True)
class Blob:
    """What one blob measured: every feature by name, plus its outline for the debug image."""
    features: dict[str, float]
    contour: np.ndarray


def _kernel(size: int) -> np.ndarray | None:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)) if size > 1 else None


class Tracker:
    """`process(rgb, depth)` → observations for every configured object, surface and derived group."""

    def __init__(self, config: TrackerConfig) -> None:
        self.config = config
        cam = config.camera
        self._size = (cam.height, cam.width)
        self._kernels = {o.name: (_kernel(o.open), _kernel(o.close)) for o in config.objects}
        self._regions = {s.name: self._region_mask(s) for s in config.surfaces}
        # (names, units) per object and derived group: fixed by the config, not worked out per frame
        self._names = {o.name: config.feature_names(o) for o in config.objects}
        self._derived_names = {g.name: config.derived_names(g) for g in config.derived}
        ext = np.array(config.extrinsics, float) if config.extrinsics is not None else None
        self._rotation = ext[:3, :3] if ext is not None else np.eye(3)
        self._translation = ext[:3, 3] * 1000.0 if ext is not None else np.zeros(3)   # mm
        self.blobs: dict[str, list[Blob]] = {}     # last frame's blobs per object, for annotate()

    # -- per frame -----------------------------------------------------------------------------
    def check(self, rgb: np.ndarray, depth: np.ndarray | None) -> None:
        """Raises FrameError unless rgb is H×W×3 uint8 (and depth H×W uint16 mm) at the configured size."""
        if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.shape != (*self._size, 3):
            raise FrameError(f"colour image is {getattr(rgb, 'shape', '?')} {getattr(rgb, 'dtype', '?')}; "
                             f"the camera config expects {self._size[0]}×{self._size[1]}×3 uint8")
        if self.config.camera.depth:
            if depth is None:
                raise FrameError("no depth image, but the camera config says depth: true")
            if depth.dtype != np.uint16 or depth.shape != self._size:
                raise FrameError(f"depth image is {depth.shape} {depth.dtype}; expected "
                                 f"{self._size[0]}×{self._size[1]} uint16 (mm) registered to the colour image")

    def process(self, rgb: np.ndarray, depth: np.ndarray | None = None) -> list[Observation]:
        """Features of one RGB frame (and its registered depth in mm)."""
        self.check(rgb, depth)
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        planes = cv2.split(rgb)
        out: list[Observation] = []
        measured: dict[str, dict[str, float]] = {}
        self.blobs = {}
        for obj in self.config.objects:
            blobs = self._blobs(obj, self.mask(obj.colour, planes, hsv), hsv, depth)
            self.blobs[obj.name] = blobs
            names, units = self._names[obj.name]
            for k, label in enumerate(self.config.published(obj)):
                feats = blobs[k].features if k < len(blobs) else None
                if feats is not None and obj.blobs == 1:
                    measured[obj.name] = feats
                out.append(_observation(label, names, units, feats))
        for surf in self.config.surfaces:
            out.append(self._painted(surf, planes, hsv))
        for group in self.config.derived:
            names, units = self._derived_names[group.name]
            values = None
            if all(ref.partition(".")[0] in measured for f in group.features for ref in (f.a, f.b) if ref):
                values = dict(zip(names, (_derive(f.op, f.a, f.b, measured) for f in group.features)))
            out.append(_observation(group.name, names, units, values))
        return out

    # -- segmentation --------------------------------------------------------------------------
    @staticmethod
    def mask(colour: ColourSpec, planes: tuple[np.ndarray, ...], hsv: np.ndarray) -> np.ndarray:
        """255 where a pixel has the colour; `planes` are the frame's R, G, B channels."""
        if colour.algorithm == "hsv":
            mask = cv2.inRange(hsv, colour.hsv[0].lo, colour.hsv[0].hi)
            for r in colour.hsv[1:]:
                mask |= cv2.inRange(hsv, r.lo, r.hi)
            return mask
        plus, minus = (_CHANNEL[c.lower()] for c in colour.algorithm.replace("Minus", " ").split())
        diff = cv2.subtract(planes[plus], planes[minus])
        return cv2.threshold(diff, colour.threshold, 255, cv2.THRESH_BINARY)[1]

    def _blobs(self, obj: ObjectSpec, mask: np.ndarray, hsv: np.ndarray, depth: np.ndarray | None) -> list[Blob]:
        opening, closing = self._kernels[obj.name]
        if opening is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, opening)
        if closing is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, closing)
        if obj.merge:                  # one region of every piece, e.g. paint that an arm cuts in two
            points = cv2.findNonZero(mask)
            if points is None or len(points) < obj.min_area:
                return []
            x, y, w, h = cv2.boundingRect(points)
            blob = self._measure(obj, mask[y:y + h, x:x + w].copy(), cv2.convexHull(points), (x, y, w, h), hsv, depth)
            return [blob] if blob is not None else []
        # outer contours, largest first (several times faster than labelling every pixel)
        contours = sorted(cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)[0],
                          key=cv2.contourArea, reverse=True)
        blobs = []
        for contour in contours:
            if len(blobs) == obj.blobs:
                break
            x, y, w, h = cv2.boundingRect(contour)
            inside = np.zeros((h, w), np.uint8)
            cv2.drawContours(inside, [contour], -1, 255, cv2.FILLED, offset=(-x, -y))
            inside &= mask[y:y + h, x:x + w]                   # holes stay out
            if cv2.countNonZero(inside) < obj.min_area:
                continue
            blob = self._measure(obj, inside, contour, (x, y, w, h), hsv, depth)
            if blob is not None:
                blobs.append(blob)
        return blobs

    def _measure(self, obj: ObjectSpec, inside: np.ndarray, contour: np.ndarray, box: tuple[int, int, int, int],
                 hsv: np.ndarray, depth: np.ndarray | None) -> Blob | None:
        x, y, w, h = box
        m = cv2.moments(inside, binaryImage=True)
        u, v = x + m["m10"] / m["m00"], y + m["m01"] / m["m00"]
        # major-axis angle, counter-clockwise on screen from the image's +u axis, in (-90, 90]
        angle = -0.5 * np.degrees(np.arctan2(2 * m["mu11"], m["mu20"] - m["mu02"]))
        angle = 90.0 if angle <= -90.0 else angle
        roi = hsv[y:y + h, x:x + w]
        hue, spread = circular_hue(cv2.calcHist([roi], [0], inside, [HUE_CIRCLE], [0, HUE_CIRCLE]).ravel())
        sat, val = cv2.mean(roi, mask=inside)[1:3]
        feats = {"u": u, "v": v, "area": m["m00"], "hue": hue, "hue_spread": spread, "saturation": sat,
                 "value": val, "angle": angle, "bx": float(x), "by": float(y), "bw": float(w), "bh": float(h)}
        if self.config.camera.depth:
            z = depth[y:y + h, x:x + w][(inside > 0)]
            z = z[z > 0]
            if z.size == 0:            # colour without a depth return: no 3-D centroid to give
                return None
            feats.update(zip(("X", "Y", "Z"), self.back_project(u, v, float(np.median(z)), obj.depth_offset)))
        return Blob(feats, contour)

    def back_project(self, u: float, v: float, z_mm: float, offset_mm: float = 0.0) -> np.ndarray:
        """Pixel and optical-axis depth → point (mm) in the root frame, or the camera's without extrinsics."""
        cam = self.config.camera
        p = np.array([(u - cam.cx) * z_mm / cam.fx, (v - cam.cy) * z_mm / cam.fy, z_mm])
        p += offset_mm * p / np.linalg.norm(p)
        return self._rotation @ p + self._translation

    # -- surfaces ------------------------------------------------------------------------------
    def _region_mask(self, surf: SurfaceSpec) -> np.ndarray | None:
        if surf.region is None:
            return None
        mask = np.zeros(self._size, np.uint8)
        cv2.fillPoly(mask, [np.array(surf.region, np.int32)], 255)
        return mask

    def _painted(self, surf: SurfaceSpec, planes: tuple[np.ndarray, ...], hsv: np.ndarray) -> Observation:
        region = self._regions[surf.name]
        paint, bare = self.mask(surf.paint, planes, hsv), self.mask(surf.bare, planes, hsv)
        if region is not None:
            paint, bare = paint & region, bare & region
        p, b = cv2.countNonZero(paint), cv2.countNonZero(bare)
        seen = p + b >= surf.min_area
        return _observation(surf.name, ("painted",), ("%",), {"painted": 100.0 * p / (p + b)} if seen else None)

    # -- debug ---------------------------------------------------------------------------------
    def annotate(self, rgb: np.ndarray, observations: list[Observation]) -> np.ndarray:
        """A copy of the frame with each blob's outline, centroid and name drawn."""
        img = rgb.copy()
        for name, blobs in self.blobs.items():
            for k, blob in enumerate(blobs):
                cv2.drawContours(img, [blob.contour], -1, (255, 0, 255), 2)
                c = (int(round(blob.features["u"])), int(round(blob.features["v"])))
                cv2.drawMarker(img, c, (255, 255, 255), cv2.MARKER_CROSS, 12, 2)
                label = name if len(blobs) == 1 else f"{name}-{k}"
                cv2.putText(img, label, (c[0] + 8, c[1] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1)
        lines = [f"{o.name}: {o.values[0]:.1f}%" for o in observations if o.names == ("painted",) and o.valid]
        for i, text in enumerate(lines):
            cv2.putText(img, text, (8, 20 + 18 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1)
        return img


def circular_hue(counts: np.ndarray) -> tuple[float, float]:
    """(mean, standard deviation) in hue steps of a histogram over the 180-step hue circle.

    Hue is an angle, so 2 and 178 average to 0, not 90: the mean is the direction of the mean
    phasor, in [0, 180); the spread is the circular standard deviation √(2 ln(1/R)), R its length.
    """
    mean = counts @ _HUE_PHASE / counts.sum()
    length = float(np.clip(abs(mean), np.finfo(float).tiny, 1.0))
    to_steps = HUE_CIRCLE / (2 * np.pi)
    hue = float(np.angle(mean) * to_steps) % HUE_CIRCLE % HUE_CIRCLE   # −1e-17 % 180 is 180.0: wrap again
    return hue, float(np.sqrt(2 * np.log(1 / length)) * to_steps)


def _observation(name: str, names: tuple[str, ...], units: tuple[str, ...],
                 feats: dict[str, float] | None) -> Observation:
    if feats is None:
        return Observation(name, names, units, np.full(len(names), np.nan), False)
    return Observation(name, names, units, np.array([feats[n] for n in names], float), True)


def _derive(op: str, a: str, b: str | None, measured: dict[str, dict[str, float]]) -> float:
    if op == "distance":
        pa, pb = (np.array([measured[o][c] for c in ("X", "Y", "Z")]) for o in (a, b))
        return float(np.linalg.norm(pa - pb))
    def value(ref: str) -> float:
        obj, _, feature = ref.partition(".")
        return measured[obj][feature]

    if op == "value":
        return value(a)
    d = value(a) - value(b)
    return abs(d) if op == "absdiff" else d

