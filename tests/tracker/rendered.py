"""Frames rendered by the simulator's camera with known object poses, and the tracker configs for them."""
from __future__ import annotations

import numpy as np

from modules.camera_tracker.config import TrackerConfig
from shared.sim.camera import DepthCamera, Primitive
from shared.scene import CameraSpec

YELLOW, RED, GREEN, GREY, BLUE = (255, 220, 0), (220, 0, 0), (0, 200, 0), (200, 200, 200), (0, 0, 255)
CAMERA = CameraSpec(position=(0.0, 0.0, 0.8))     # looks along root +x from 0.8 m up


def pose(x: float, y: float, z: float, roll_deg: float = 0.0) -> np.ndarray:
    """4×4 at (x, y, z) m, rotated by `roll_deg` about root x (the camera's optical axis)."""
    a = np.radians(roll_deg)
    T = np.eye(4)
    T[1:3, 1:3] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    T[:3, 3] = (x, y, z)
    return T


def camera() -> DepthCamera:
    return DepthCamera(CAMERA)


def config(objects: list[dict], surfaces: list[dict] | None = None, derived: list[dict] | None = None,
           cam: DepthCamera | None = None) -> TrackerConfig:
    """A tracker config with the rendered camera's intrinsics and extrinsics (root ← optical)."""
    cam = cam or camera()
    s = cam.spec
    return TrackerConfig.model_validate({
        "camera": {"width": s.width, "height": s.height, "fx": s.fx, "fy": s.fy, "cx": s.cx, "cy": s.cy},
        "extrinsics": cam.pose.tolist(), "objects": objects, "surfaces": surfaces or [],
        "derived": derived or []})


def hsv_of(hue_lo: int, hue_hi: int) -> dict:
    return {"hsv": [{"lo": [hue_lo, 120, 120], "hi": [hue_hi, 255, 255]}]}


YELLOW_HSV = hsv_of(20, 35)
GREEN_HSV = hsv_of(50, 70)
BLUE_HSV = hsv_of(110, 130)
GREY_HSV = {"hsv": [{"lo": [0, 0, 150], "hi": [180, 30, 230]}]}


def wall(painted: set[int], x: float = 1.2, rows: int = 4, cols: int = 4, square: float = 0.2) -> list[Primitive]:
    """A paint wall as the simulator builds it: squares of 95 % pitch, painted ones blue."""
    out = []
    for i in range(rows * cols):
        r, c = divmod(i, cols)
        centre = (x, (c - (cols - 1) / 2) * square, 0.8 + (r - (rows - 1) / 2) * square)
        out.append(Primitive("box", np.array([0.01, 0.95 * square, 0.95 * square]), pose(*centre),
                             BLUE if i in painted else GREY))
    return out
