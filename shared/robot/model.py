"""The robot description every part of the project reads: joints, limits, drives, kinematics.

One file per robot in `robots/<name>/robot.yaml` is the single source of truth; the URDF
beside it is generated from it. Angles are in degrees and lengths in metres, as in TEO's
configuration files.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Friction:
    """Per-joint friction at the joint side: tau = coulomb * sign(qdot) + viscous * qdot."""
    coulomb: float = 0.0   # N·m
    viscous: float = 0.0   # N·m·s/rad


@dataclass(frozen=True)
class Drive:
    """What a motor drive needs to turn joint units into drive units (TechnosoftIposBase)."""
    can_id: int
    encoder_pulses: int = 4096
    gear_ratio: float = 160.0          # tr = gearbox × extra transmission
    reverse: bool = False
    peak_current: float = 10.0         # A, iPOS current scaling
    torque_constant: float = 0.0706    # k, N·m/A at the motor


@dataclass(frozen=True)
class DHLink:
    """Standard DH row as KDL's Frame::DH(A, alpha, D, theta): theta = q + offset (degrees)."""
    offset: float
    d: float
    a: float
    alpha: float
    mass: float = 0.0


@dataclass(frozen=True)
class Joint:
    name: str
    lower: float                 # deg, soft limit
    upper: float                 # deg, soft limit
    max_velocity: float = 50.0   # deg/s
    drive: Drive | None = None
    friction: Friction = field(default_factory=Friction)

    def within(self, value_deg: float) -> bool:
        return bool(np.isfinite(value_deg)) and self.lower <= value_deg <= self.upper


@dataclass(frozen=True)
class Part:
    """A kinematic chain served as one control board (e.g. TEO's leftArm)."""
    name: str
    joints: tuple[Joint, ...]
    base: np.ndarray             # 4×4 H0: root → first joint frame
    links: tuple[DHLink, ...]
    tool: np.ndarray             # 4×4 HN: last link → tool point

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])


@dataclass(frozen=True)
class Robot:
    name: str
    parts: dict[str, Part]
    description: str = ""

    def part(self, name: str) -> Part:
        try:
            return self.parts[name]
        except KeyError:
            raise KeyError(f"robot {self.name!r} has no part {name!r}; parts: {sorted(self.parts)}") from None
