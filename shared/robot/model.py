"""The robot description every part of the project reads: joints, limits, drives, kinematics.

One file per robot in `robots/<name>/robot.yaml` is the single source of truth; the URDF
beside it is generated from it. Angles are in degrees and lengths in metres, as in TEO's
configuration files.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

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
    sampling_period: float = 0.001     # s, the drive's velocity/acceleration time unit
    absolute_encoder_id: int | None = None   # CAN id of the CUI absolute encoder, if any


@dataclass(frozen=True)
class Inertial:
    """A rigid body's mass properties in its own link frame (URDF <inertial>).

    `com` is the centre of mass in the link frame; `inertia` is the 3×3 tensor about the
    centre of mass, in the link frame's axes.
    """
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))


@dataclass(frozen=True)
class DHLink:
    """Standard DH row as KDL's Frame::DH(A, alpha, D, theta): theta = q + offset (degrees).

    `mass` is the DH table's point mass (what TEO's KDL controller uses for gravity);
    `inertial` is the full body carried by this joint, for simulation.
    """
    offset: float
    d: float
    a: float
    alpha: float
    mass: float = 0.0
    inertial: Inertial = field(default_factory=Inertial)


@dataclass(frozen=True)
class Joint:
    name: str
    lower: float                 # deg, soft limit
    upper: float                 # deg, soft limit
    max_velocity: float = 50.0   # deg/s
    drive: Drive | None = None
    max_torque: float = 0.0      # N·m at the joint (peak drive current · k · tr unless given)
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
    parent: str = ""             # body the chain hangs from (its URDF parent link)
    link_radius: float = 0.04    # m, radius of the generated link cylinders

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def tool_link(self) -> str:
        """Name of the URDF link at the tool point, e.g. `leftArmTool`."""
        return f"{self.name}Tool"

    def clip(self, q_deg: np.ndarray) -> np.ndarray:
        """Clamps joint values (…, dof) into the soft limits."""
        return np.clip(q_deg, self.lower, self.upper)


@dataclass(frozen=True)
class Shape:
    """A primitive used as both visual and collision geometry, posed in its link frame."""
    kind: str                    # "box" (size = sx sy sz), "cylinder" (radius, length along z), "sphere" (radius)
    size: tuple[float, ...]
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))


@dataclass(frozen=True)
class Body:
    """A link welded to its parent (trunk, head, a camera frame): fixed geometry and mass."""
    name: str
    parent: str | None           # None for the root body
    pose: np.ndarray             # 4×4 pose in the root frame
    inertial: Inertial = field(default_factory=Inertial)
    shapes: tuple[Shape, ...] = ()


@dataclass(frozen=True)
class Robot:
    name: str
    parts: dict[str, Part]
    description: str = ""
    bodies: tuple[Body, ...] = ()          # bodies[0] is the root
    source: Path | None = None             # the robot.yaml it was read from

    @property
    def root(self) -> str:
        return self.bodies[0].name if self.bodies else "base"

    @property
    def urdf_path(self) -> Path | None:
        """Where the generated URDF lives beside robot.yaml (`<name>.urdf`)."""
        return self.source.parent / f"{self.name}.urdf" if self.source else None

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(f"robot {self.name!r} has no body {name!r}; bodies: {[b.name for b in self.bodies]}")

    def part(self, name: str) -> Part:
        try:
            return self.parts[name]
        except KeyError:
            raise KeyError(f"robot {self.name!r} has no part {name!r}; parts: {sorted(self.parts)}") from None
