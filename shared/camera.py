"""Pinhole intrinsics of an RGB-D camera, as both the simulator's scene files and the camera
tracker's configs give them (defaults: TEO's Xtion, 640×480, fx = fy = 525)."""
from __future__ import annotations

from pydantic import Field

from shared.yamlfile import Spec


class Intrinsics(Spec):
    width: int = Field(640, gt=0)
    height: int = Field(480, gt=0)
    fx: float = Field(525.0, gt=0)
    fy: float = Field(525.0, gt=0)
    cx: float = 319.5
    cy: float = 239.5
