"""A simulated Xtion RGB-D camera rendered without a display: vectorized numpy ray casting.

DART's OSG viewer needs an X display, so the camera casts one ray per pixel against the scene's
primitive shapes (boxes, spheres, cylinders) itself, each primitive only over the pixel rectangle
its bounding box (clipped at the near plane) projects to, with a z-buffer. Primitives marked
`static` (the wall, the fixed trunk and head) are cast once and kept as a layer of depth and
primitive ids, so a frame costs only the moving links plus a copy; the layer is re-cast when a
static primitive's geometry changes and re-coloured when its colour does (a square painted).
Colours are flat, so a colour tracker segments objects exactly; depth is the optical-axis
distance in mm (0 = no return, as OpenNI reports).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from shared.scene import CameraSpec

# optical frame (x right, y down, z forward) expressed in the root frame (x forward, z up)
_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
# the bounding box's 12 edges: corner pairs that differ in one coordinate
_EDGES = np.array([(a, b) for a in range(8) for b in range(a + 1, 8)
                   if np.count_nonzero(_CORNERS[a] != _CORNERS[b]) == 1])


@dataclass(frozen=True)
class Primitive:
    """A shape to render: `size` is box extents (x y z), sphere (r,) or cylinder (r, h) along z.
    `static` promises the pose and size never change, so the camera may cache its rays."""
    kind: Literal["box", "sphere", "cylinder"]
    size: np.ndarray
    pose: np.ndarray          # 4×4, root ← shape
    colour: tuple[int, int, int]
    static: bool = False

    def half_extents(self) -> np.ndarray:
        s = np.asarray(self.size, float)
        if self.kind == "box":
            return s / 2
        if self.kind == "sphere":
            return np.full(3, s[0])
        return np.array([s[0], s[0], s[1] / 2])


def camera_pose(spec: CameraSpec, mount: np.ndarray | None = None) -> np.ndarray:
    """4×4 root ← optical frame: `mount` (the robot's camera frame) or `spec.position` looking
    along root +x, panned left by `spec.yaw_deg` about the (upright) mount's vertical, the optical
    −y axis, then tilted down by `spec.pitch_deg` about the panned optical x axis."""
    if mount is None:
        if spec.position is None:
            raise ValueError("camera needs a mount frame from the robot or a `position`")
        mount = np.eye(4)
        mount[:3, :3], mount[:3, 3] = _OPTICAL, spec.position
    y, p = np.radians(spec.yaw_deg), -np.radians(spec.pitch_deg)
    pan, tilt = np.eye(4), np.eye(4)
    pan[0:3:2, 0:3:2] = [[np.cos(y), -np.sin(y)], [np.sin(y), np.cos(y)]]
    tilt[1:3, 1:3] = [[np.cos(p), -np.sin(p)], [np.sin(p), np.cos(p)]]
    return np.asarray(mount, float) @ pan @ tilt


@dataclass(frozen=True)
class _Layer:
    """The static primitives cast once: z-buffer (m), depth (mm) and 1-based primitive ids."""
    key: tuple
    zbuf: np.ndarray
    depth: np.ndarray
    ids: np.ndarray


class DepthCamera:
    """Pinhole RGB-D camera with registered colour and depth (same viewpoint and intrinsics)."""

    def __init__(self, spec: CameraSpec, mount: np.ndarray | None = None) -> None:
        self.spec = spec
        self.pose = camera_pose(spec, mount)
        self._from_root = np.linalg.inv(self.pose)                     # camera ← root
        u, v = np.meshgrid(np.arange(spec.width), np.arange(spec.height))
        # ray directions with unit z: the ray parameter t is the depth along the optical axis
        self._rays = np.stack([(u - spec.cx) / spec.fx, (v - spec.cy) / spec.fy,
                               np.ones_like(u, float)], axis=-1).astype(np.float32)
        self._layer: _Layer | None = None
        self._colours: tuple | None = None               # of the static primitives in `_rgb`
        self._rgb = np.empty((spec.height, spec.width, 3), np.uint8)

    def project(self, point: np.ndarray) -> tuple[float, float, float]:
        """Pixel (u, v) and depth (m) of a root-frame point."""
        x, y, z = (self._from_root @ np.append(point, 1.0))[:3]
        s = self.spec
        return s.fx * x / z + s.cx, s.fy * y / z + s.cy, z

    def render(self, primitives: list[Primitive]) -> tuple[np.ndarray, np.ndarray]:
        """Returns (rgb uint8 H×W×3, depth uint16 H×W in mm)."""
        static = [p for p in primitives if p.static]
        layer = self._static_layer(static)
        colours = tuple(p.colour for p in static)
        if colours != self._colours:
            palette = np.array([self.spec.background, *colours], np.uint8)
            self._rgb, self._colours = palette[layer.ids], colours
        rgb, zbuf, depth = self._rgb.copy(), layer.zbuf.copy(), layer.depth.copy()
        for prim in primitives:
            if prim.static:
                continue
            cast = self._cast(prim, zbuf)
            if cast is not None:
                window, hit, t = cast
                rgb[window][hit] = prim.colour
                depth[window][hit] = np.rint(t[hit] * 1000.0)
        return rgb, depth

    def _static_layer(self, static: list[Primitive]) -> _Layer:
        key = tuple((p.kind, np.asarray(p.size, float).tobytes(), np.asarray(p.pose, float).tobytes())
                    for p in static)
        if self._layer is None or self._layer.key != key:
            s = self.spec
            zbuf = np.full((s.height, s.width), np.inf, np.float32)
            ids = np.zeros((s.height, s.width), np.uint16)
            for k, prim in enumerate(static, start=1):
                cast = self._cast(prim, zbuf)
                if cast is not None:
                    ids[cast[0]][cast[1]] = k
            depth = np.where(np.isfinite(zbuf), np.rint(zbuf * 1000.0), 0).astype(np.uint16)
            self._layer, self._colours = _Layer(key, zbuf, depth, ids), None
        return self._layer

    def _cast(self, prim: Primitive, zbuf: np.ndarray) -> tuple[tuple[slice, slice], np.ndarray, np.ndarray] | None:
        """Casts the primitive's window into `zbuf`; returns (window, pixels it won, their depths m)."""
        window = self._window(prim)
        if window is None:
            return None
        s = self.spec
        local = np.linalg.solve(prim.pose, self.pose)            # shape ← camera
        rays = self._rays[window] @ local[:3, :3].T.astype(np.float32)
        t = _INTERSECT[prim.kind](local[:3, 3].astype(np.float32), rays, prim)
        zb = zbuf[window]
        hit = (t >= s.near) & (t <= s.far) & (t < zb)
        zb[hit] = t[hit]
        return window, hit, t

    def _window(self, prim: Primitive) -> tuple[slice, slice] | None:
        """Pixel rows/cols where the primitive's bounding box lies between the clip planes, or None."""
        s = self.spec
        corners = (np.c_[_CORNERS * prim.half_extents(), np.ones(8)] @ (self._from_root @ prim.pose).T)[:, :3]
        z = corners[:, 2]
        if (z < s.near).all() or (z > s.far).all():
            return None
        pts = corners[z >= s.near]
        a, b = corners[_EDGES[:, 0]], corners[_EDGES[:, 1]]
        cross = (a[:, 2] < s.near) != (b[:, 2] < s.near)
        if cross.any():                                              # clip the box at the near plane
            a, b = a[cross], b[cross]
            f = (s.near - a[:, 2]) / (b[:, 2] - a[:, 2])
            pts = np.vstack([pts, a + f[:, None] * (b - a)])
        u = s.fx * pts[:, 0] / pts[:, 2] + s.cx
        v = s.fy * pts[:, 1] / pts[:, 2] + s.cy
        u0, u1 = max(int(np.floor(u.min())), 0), min(int(np.ceil(u.max())) + 1, s.width)
        v0, v1 = max(int(np.floor(v.min())), 0), min(int(np.ceil(v.max())) + 1, s.height)
        return (slice(v0, v1), slice(u0, u1)) if u0 < u1 and v0 < v1 else None


def _box(o: np.ndarray, d: np.ndarray, prim: Primitive) -> np.ndarray:
    h = prim.half_extents().astype(np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1, t2 = (-h - o) * inv, (h - o) * inv
        near = np.fmax.reduce(np.minimum(t1, t2), axis=-1)      # fmax/fmin skip the 0·inf NaNs
        far = np.fmin.reduce(np.maximum(t1, t2), axis=-1)
    return np.where((far >= near) & (near > 0), near, np.inf)


def _sphere(o: np.ndarray, d: np.ndarray, prim: Primitive) -> np.ndarray:
    r = float(prim.size[0])
    a = np.einsum("...i,...i", d, d)
    b = d @ o
    disc = b * b - a * (o @ o - r * r)
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / a
    return np.where((disc >= 0) & (t > 0), t, np.inf)


def _cylinder(o: np.ndarray, d: np.ndarray, prim: Primitive) -> np.ndarray:
    r, h = float(prim.size[0]), float(prim.size[1]) / 2
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    a = dx * dx + dy * dy
    b = o[0] * dx + o[1] * dy
    disc = b * b - a * (o[0] ** 2 + o[1] ** 2 - r * r)
    with np.errstate(invalid="ignore", divide="ignore"):
        side = (-b - np.sqrt(disc)) / a
        side = np.where((disc >= 0) & (side > 0) & (np.abs(o[2] + side * dz) <= h), side, np.inf)
        cap = (np.copysign(h, o[2]) - o[2]) / dz                       # the cap facing the camera
    cx, cy = o[0] + cap * dx, o[1] + cap * dy
    cap = np.where((cap > 0) & (cx * cx + cy * cy <= r * r), cap, np.inf)
    return np.minimum(side, cap)


_INTERSECT = {"box": _box, "sphere": _sphere, "cylinder": _cylinder}
