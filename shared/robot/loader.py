"""Reads `robots/<name>/robot.yaml` into the model of `shared.robot.model`.

The file is validated field by field (pydantic) and every error names the file, the line and
the field path, so a typo in a limit or a CAN id is found before anything moves. Bodies are
described as a CAD export would give them: poses, centres of mass, inertia axes and shape
centres in the root frame with all joints at zero; the loader moves them into link frames.
"""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from shared.yamlfile import Spec, YamlFileError, read_yaml, validate

from .model import Body, DHLink, Drive, Friction, Inertial, Joint, Part, Robot, Shape

Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNegative = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
CanId = Annotated[int, Field(strict=True, ge=1, le=127)]
Name = Annotated[str, Field(strict=True, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")]
Vec3 = tuple[Real, Real, Real]
Row4 = tuple[Real, Real, Real, Real]
Matrix4 = tuple[Row4, Row4, Row4, Row4]


class RobotFileError(YamlFileError):
    """A robot.yaml that cannot be used; each line of the message names file, line and field."""


def robots_dir() -> Path:
    """The project's `robots/` folder, where each robot has `<name>/robot.yaml`."""
    return Path(__file__).resolve().parents[2] / "robots"


def _rigid(m: Matrix4, what: str) -> np.ndarray:
    """Checks that a 4×4 is a rigid transform (orthonormal rotation, last row 0 0 0 1)."""
    T = np.array(m, dtype=float)
    R = T[:3, :3]
    if not np.allclose(T[3], [0, 0, 0, 1], atol=1e-9):
        raise ValueError(f"{what}: last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise ValueError(f"{what}: the 3×3 block is not a rotation (orthonormal, det +1)")
    return T


class InertialSpec(Spec):
    mass: NonNegative = 0.0
    com: Vec3 = (0.0, 0.0, 0.0)
    inertia: tuple[Real, Real, Real, Real, Real, Real] = (0.0,) * 6   # ixx iyy izz ixy ixz iyz

    @model_validator(mode="after")
    def _physical(self) -> InertialSpec:
        ixx, iyy, izz = self.inertia[:3]
        if self.mass > 0 and any(v != 0 for v in self.inertia):
            eig = np.linalg.eigvalsh(self.tensor())
            if eig[0] < 0:
                raise ValueError(f"inertia is not positive semi-definite (eigenvalues {eig.round(9).tolist()})")
            if ixx > iyy + izz + 1e-12 or iyy > ixx + izz + 1e-12 or izz > ixx + iyy + 1e-12:
                raise ValueError("inertia breaks the triangle inequality (ixx ≤ iyy + izz, …)")
        return self

    def tensor(self) -> np.ndarray:
        ixx, iyy, izz, ixy, ixz, iyz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])

    def in_frame(self, T_root_link: np.ndarray) -> Inertial:
        """Re-expresses root-frame mass properties in the link frame posed at T_root_link."""
        R, p = T_root_link[:3, :3], T_root_link[:3, 3]
        return Inertial(mass=self.mass, com=R.T @ (np.array(self.com) - p), inertia=R.T @ self.tensor() @ R)


class ShapeSpec(Spec):
    box: Vec3 | None = None
    cylinder: tuple[Positive, Positive] | None = None     # radius, length (along z)
    sphere: Positive | None = None
    at: Vec3 = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _one_kind(self) -> ShapeSpec:
        given = [k for k in ("box", "cylinder", "sphere") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"a shape needs exactly one of box, cylinder, sphere; got {given or 'none'}")
        if self.box is not None and min(self.box) <= 0:
            raise ValueError(f"box sizes must be positive, got {list(self.box)}")
        return self

    def in_frame(self, T_root_link: np.ndarray) -> Shape:
        kind = "box" if self.box else "cylinder" if self.cylinder else "sphere"
        size = tuple(self.box or self.cylinder or (self.sphere,))
        pose = np.eye(4)
        pose[:3, 3] = self.at
        return Shape(kind=kind, size=size, pose=np.linalg.solve(T_root_link, pose))


class BodySpec(InertialSpec):
    name: Name
    parent: Name | None = None
    pose: Vec3 | Matrix4 = (0.0, 0.0, 0.0)
    shapes: tuple[ShapeSpec, ...] = ()

    def pose_matrix(self) -> np.ndarray:
        if len(self.pose) == 3:
            T = np.eye(4)
            T[:3, 3] = self.pose
            return T
        return _rigid(self.pose, "pose")

    @field_validator("pose")
    @classmethod
    def _pose_rigid(cls, v: Any) -> Any:
        if len(v) == 4:
            _rigid(v, "pose")
        return v


class DriveSpec(Spec):
    can_id: CanId
    absolute_encoder_id: CanId | None = None
    encoder_pulses: Annotated[int, Field(strict=True, gt=0)] = 4096
    gear_ratio: Positive = 160.0
    reverse: Annotated[bool, Field(strict=True)] = False
    peak_current: Positive = 10.0
    torque_constant: Positive = 0.0706
    sampling_period: Positive = 0.001


class FrictionSpec(Spec):
    coulomb: NonNegative = 0.0
    viscous: NonNegative = 0.0


class DHSpec(Spec):
    offset: Real
    d: Real
    a: Real
    alpha: Real
    mass: NonNegative = 0.0


class JointSpec(Spec):
    name: Name
    limits: tuple[Real, Real]
    max_velocity: Positive = 50.0
    max_torque: Positive | None = None
    dh: DHSpec
    drive: DriveSpec | None = None
    friction: FrictionSpec = FrictionSpec()
    body: InertialSpec = InertialSpec()

    @field_validator("limits")
    @classmethod
    def _ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not v[0] < v[1]:
            raise ValueError(f"limits must be [lower, upper] with lower < upper, got {list(v)}")
        return v

    @model_validator(mode="after")
    def _torque_known(self) -> JointSpec:
        if self.max_torque is None and self.drive is None:
            raise ValueError("a joint needs a drive or a max_torque (N·m)")
        return self

    def torque(self) -> float:
        if self.max_torque is not None:
            return self.max_torque
        assert self.drive is not None
        return self.drive.peak_current * self.drive.torque_constant * self.drive.gear_ratio


class PartSpec(Spec):
    parent: Name | None = None
    link_radius: Positive = 0.04
    base: Matrix4
    tool: Matrix4
    joint_defaults: dict[Literal["max_velocity", "friction", "drive"], Any] = {}
    joints: tuple[JointSpec, ...] = Field(min_length=1)

    @field_validator("base", "tool")
    @classmethod
    def _transform_rigid(cls, v: Matrix4) -> Matrix4:
        _rigid(v, "transform")
        return v


class RobotSpec(Spec):
    name: Name
    description: str = ""
    bodies: tuple[BodySpec, ...] = Field(min_length=1)
    parts: dict[Name, PartSpec] = Field(min_length=1)

    @model_validator(mode="after")
    def _names(self) -> RobotSpec:
        bodies = [b.name for b in self.bodies]
        if self.bodies[0].parent is not None:
            raise ValueError(f"the first body ({bodies[0]}) is the root and takes no parent")
        for i, b in enumerate(self.bodies[1:], 1):
            if b.parent not in bodies[:i]:
                raise ValueError(f"body {b.name!r}: parent {b.parent!r} must be an earlier body, one of {bodies[:i]}")
        for pname, p in self.parts.items():
            if p.parent is not None and p.parent not in bodies:
                raise ValueError(f"part {pname!r}: parent {p.parent!r} is not a body, one of {bodies}")
        names = bodies + [j.name for p in self.parts.values() for j in p.joints] + [f"{p}Tool" for p in self.parts]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"names must be unique across bodies, joints and tools; repeated: {dup}")
        return self


def _apply_defaults(raw: Any) -> None:
    """Fills each joint from its part's `joint_defaults` (dicts merged key by key), in place."""
    if not isinstance(raw, dict) or not isinstance(raw.get("parts"), dict):
        return
    for part in raw["parts"].values():
        if not isinstance(part, dict) or not isinstance(part.get("joint_defaults"), dict):
            continue
        for joint in part.get("joints") or ():
            if not isinstance(joint, dict):
                continue
            for key, value in part["joint_defaults"].items():
                if key not in joint:
                    joint[key] = copy.deepcopy(value)
                elif isinstance(value, dict) and isinstance(joint[key], dict):
                    for k, v in value.items():
                        joint[key].setdefault(k, copy.deepcopy(v))


def _resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.is_file():
        return p
    if p.is_dir():
        return p / "robot.yaml"
    candidate = robots_dir() / str(name_or_path) / "robot.yaml"
    if not candidate.is_file():
        known = sorted(d.name for d in robots_dir().iterdir() if (d / "robot.yaml").is_file())
        raise FileNotFoundError(f"no robot {str(name_or_path)!r}: {candidate} does not exist; known robots: {known}")
    return candidate


def _build(spec: RobotSpec, source: Path) -> Robot:
    bodies: list[Body] = []
    for b in spec.bodies:
        T = b.pose_matrix()
        bodies.append(Body(name=b.name, parent=b.parent, pose=T, inertial=b.in_frame(T),
                           shapes=tuple(s.in_frame(T) for s in b.shapes)))
    root = spec.bodies[0].name
    parts: dict[str, Part] = {}
    for pname, p in spec.parts.items():
        base = np.array(p.base, dtype=float)
        joints, links = [], []
        T = base                                   # pose of link i's frame (joint i's) at q = 0
        for j in p.joints:
            joints.append(Joint(
                name=j.name, lower=j.limits[0], upper=j.limits[1], max_velocity=j.max_velocity, max_torque=j.torque(),
                drive=Drive(**j.drive.model_dump()) if j.drive else None,
                friction=Friction(**j.friction.model_dump())))
            links.append(DHLink(**j.dh.model_dump(), inertial=j.body.in_frame(T)))
            T = T @ dh_matrix(j.dh.offset, j.dh.d, j.dh.a, j.dh.alpha)
        parts[pname] = Part(name=pname, joints=tuple(joints), base=base, links=tuple(links),
                            tool=np.array(p.tool, dtype=float), parent=p.parent or root,
                            link_radius=p.link_radius)
    return Robot(name=spec.name, parts=parts, description=spec.description, bodies=tuple(bodies), source=source)


def dh_matrix(theta_deg: float, d: float, a: float, alpha_deg: float) -> np.ndarray:
    """KDL Frame::DH(a, alpha, d, theta) = RotZ(theta)·TransZ(d)·TransX(a)·RotX(alpha)."""
    ct, st = np.cos(np.radians(theta_deg)), np.sin(np.radians(theta_deg))
    ca, sa = np.cos(np.radians(alpha_deg)), np.sin(np.radians(alpha_deg))
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def load_robot(name_or_path: str | Path) -> Robot:
    """Loads a robot by name (`robots/<name>/robot.yaml`) or by path to its yaml or folder.

    Raises FileNotFoundError for an unknown robot and RobotFileError, naming file, line and
    field, for a file that is not valid YAML or not a valid robot description.
    """
    path = _resolve(name_or_path)
    raw = read_yaml(path, RobotFileError)
    _apply_defaults(raw)
    spec = validate(RobotSpec, raw, path, RobotFileError)
    return _build(spec, path.resolve())
