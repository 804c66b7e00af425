"""The DART world: the robot from its URDF on a fixed root, scene objects, 1 ms steps, and per
joint what a motor drive offers (position servo, velocity, torque) with friction from the robot file.

Joint friction is DART's own: Coulomb friction as a joint constraint and viscous friction as joint
damping. A position setpoint is a velocity servo (DART's SERVO actuator, bounded by the drive's
peak torque) commanding v = clip(gain·error, ±max velocity), as a drive's profile position mode.
DART integrates every 1 ms with the actuator commands held; the Python position loop and the
paint check run every `CONTROL_STEPS` steps (200 Hz, like a drive's position loop over its fast
inner loop), which keeps a real-time world cheap enough to leave the CPU to the camera. At the
arm's top joint speeds the hand moves under 12 mm in 5 ms, so a pass that comes within 0.12 m
of a square's centre is missed only when it grazes that circle by less than 0.2 mm.
Scene objects are DART SimpleFrames; attaching one re-parents it to a hand's tool body.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import dartpy as dart
import numpy as np
from scipy.spatial.transform import Rotation

from shared.contracts.board import HW_MODES
from shared.robot.model import Part, Robot

from .camera import Primitive
from .rollout import Snapshot
from shared.scene import ObjectSpec, PaintWall, SceneSpec

CONTROL_STEPS = 5          # DART steps per position-servo update and paint check (5 ms at dt = 1 ms)
_SHAPES = {"BoxShape": "box", "SphereShape": "sphere", "CylinderShape": "cylinder"}


class CommandError(ValueError):
    """A setpoint or scene command that is refused; nothing moved."""


@dataclass
class PartDrive:
    """One part's joints in the skeleton, their modes and limits."""
    part: Part
    joints: list[dart.dynamics.Joint]
    tool: dart.dynamics.BodyNode
    dofs: np.ndarray                                  # indices in the skeleton
    modes: list[str] = field(default_factory=list)
    max_vel: np.ndarray = field(default_factory=lambda: np.zeros(0))  # rad/s
    max_torque: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _peak_torque(joint) -> float:
    """Joint-side torque at the drive's peak current: I·k·gear (TechnosoftIposBase)."""
    d = joint.drive
    return d.peak_current * d.torque_constant * d.gear_ratio if d else 100.0


def load_skeleton(robot: Robot) -> dart.dynamics.Skeleton:
    """The robot's generated URDF, welded to the world (DART's default root is a free joint)."""
    if robot.urdf_path is None or not robot.urdf_path.exists():
        raise FileNotFoundError(f"robot {robot.name!r} has no generated URDF at {robot.urdf_path}")
    loader = dart.utils.DartLoader()
    opts = dart.utils.DartLoaderOptions()
    opts.mDefaultRootJointType = dart.utils.DartLoaderRootJointType.FIXED
    loader.setOptions(opts)
    skel = loader.parseSkeleton(str(robot.urdf_path))
    if skel is None:
        raise ValueError(f"DART could not parse {robot.urdf_path}")
    return skel


class SimWorld:
    """The live simulation. Not thread-safe: the module serialises access with one lock."""

    def __init__(self, robot: Robot, scene: SceneSpec, dt: float = 0.001, servo_gain: float = 20.0) -> None:
        self.robot, self.scene, self.servo_gain = robot, scene, servo_gain
        self.world = dart.simulation.World()
        self.world.setGravity(np.array([0.0, 0.0, -9.81]))
        self.world.setTimeStep(dt)
        self.skel = load_skeleton(robot)
        self.world.addSkeleton(self.skel)
        n = self.skel.getNumDofs()
        # per skeleton DoF: servo (pos) or direct command (vel: rad/s, torq: N·m), target, speed limit
        self._servo, self._target, self._vmax = np.zeros(n, bool), np.zeros(n), np.zeros(n)
        self.parts = {name: self._drive(part) for name, part in robot.parts.items()}
        for d in self.parts.values():
            self._vmax[d.dofs] = d.max_vel
        self.wall = PaintWall(scene.wall) if scene.wall else None
        self._squares = self._make_wall()
        self.objects: dict[str, dart.dynamics.SimpleFrame] = {}
        self.held: dict[str, str] = {}                # object → part
        self.grips = {spec.name: spec.grip for spec in scene.objects}
        for spec in scene.objects:
            self.objects[spec.name] = self._make_object(spec)
        self._shapes = self._visuals()
        self.reset()

    # -- construction ----------------------------------------------------------------------------
    def _drive(self, part: Part) -> PartDrive:
        joints = []
        for j in part.joints:
            joint = self.skel.getJoint(j.name)
            if joint is None:
                raise ValueError(f"{self.robot.urdf_path}: no joint {j.name!r} of part {part.name}")
            joint.setLimitEnforcement(True)
            joint.setPositionLowerLimit(0, np.radians(j.lower))
            joint.setPositionUpperLimit(0, np.radians(j.upper))
            joint.setCoulombFriction(0, j.friction.coulomb)
            joint.setDampingCoefficient(0, j.friction.viscous)
            tau = _peak_torque(j)
            joint.setForceLowerLimit(0, -tau)
            joint.setForceUpperLimit(0, tau)
            joints.append(joint)
        tool = self.skel.getBodyNode(part.tool_link)
        if tool is None:
            raise ValueError(f"{self.robot.urdf_path}: no tool link {part.tool_link!r}")
        return PartDrive(part, joints, tool, np.array([jt.getIndexInSkeleton(0) for jt in joints]),
                         max_vel=np.radians([j.max_velocity for j in part.joints]),
                         max_torque=np.array([_peak_torque(j) for j in part.joints]))

    def _make_wall(self) -> list[dart.dynamics.SimpleFrame]:
        if self.wall is None:
            return []
        s = self.wall.spec
        squares = []
        for i, centre in enumerate(self.wall.centres):
            f = dart.dynamics.SimpleFrame(dart.dynamics.Frame.World(), f"wall/{i}")
            f.setShape(dart.dynamics.BoxShape(np.array([s.thickness, 0.95 * s.square, 0.95 * s.square])))
            f.createVisualAspect()
            f.setTranslation(centre + [s.thickness / 2, 0, 0])   # the painted face is at the centre
            squares.append(f)
        return squares

    @staticmethod
    def _make_object(spec: ObjectSpec) -> dart.dynamics.SimpleFrame:
        shape = {"box": lambda s: dart.dynamics.BoxShape(np.array(s)),
                 "sphere": lambda s: dart.dynamics.SphereShape(s[0]),
                 "cylinder": lambda s: dart.dynamics.CylinderShape(s[0], s[1])}[spec.shape](spec.size)
        f = dart.dynamics.SimpleFrame(dart.dynamics.Frame.World(), spec.name)
        f.setShape(shape)
        f.createVisualAspect().setRGB(np.array(spec.colour) / 255.0)
        return f

    # -- state -----------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.world.getTime()

    def part(self, name: str) -> PartDrive:
        try:
            return self.parts[name]
        except KeyError:
            raise CommandError(f"unknown part {name!r}; parts: {sorted(self.parts)}") from None

    def obj(self, name: str) -> dart.dynamics.SimpleFrame:
        try:
            return self.objects[name]
        except KeyError:
            raise CommandError(f"unknown object {name!r}; objects: {sorted(self.objects)}") from None

    def reset(self) -> None:
        """Robot at zero, at rest, holding zero in position mode; objects and wall as in the scene."""
        self.world.reset()
        self.skel.resetPositions()
        self.skel.resetVelocities()
        self.skel.resetCommands()
        for d in self.parts.values():
            d.modes = ["pos"] * d.part.dof
            for dof, joint in zip(d.dofs, d.joints):
                self._set_drive(dof, joint, "pos", 0.0)
        self._actuate()
        for name in list(self.held):
            self.detach(name)
        for spec in self.scene.objects:
            self._place(self.objects[spec.name], np.array(spec.position, float), np.zeros(3))
            if spec.attached_to:
                self.attach(spec.name, spec.attached_to)
        if self.wall:
            self.wall.reset()
            for f in self._squares:
                f.getVisualAspect().setRGB(np.array(self.wall.spec.colour) / 255.0)
            self._paint()

    def positions(self, name: str) -> np.ndarray:
        """Joint positions of a part in degrees."""
        return np.degrees(self.skel.getPositions()[self.part(name).dofs])

    def joint_state(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
        """(positions deg, velocities deg/s, applied torques N·m, modes) of a part."""
        d = self.part(name)
        tau = self.skel.getForces()[d.dofs] + self.skel.getConstraintForces()[d.dofs]
        return (np.degrees(self.skel.getPositions()[d.dofs]),
                np.degrees(self.skel.getVelocities()[d.dofs]), tau, list(d.modes))

    def tool_point(self, name: str) -> np.ndarray:
        return self.part(name).tool.getWorldTransform().translation()

    def painting_points(self) -> np.ndarray:
        """(K, 3): per part, the object it holds, or its tool point."""
        holders = {p: o for o, p in self.held.items()}
        return np.array([self.objects[holders[n]].getWorldTransform().translation() if n in holders
                         else d.tool.getWorldTransform().translation() for n, d in self.parts.items()])

    def snapshot(self) -> Snapshot:
        """A copy of what a rollout needs, so it never touches the live world."""
        return Snapshot(self.robot, {n: self.positions(n) for n in self.parts}, dict(self.held),
                        {n: self.pose(n).copy() for n in self.objects if n not in self.held},
                        self.wall.spec if self.wall else None, dict(self.grips))

    # -- commands (validated first: a refused command moves nothing) ------------------------------
    def command(self, name: str, mode: str, values: np.ndarray, joints: list[int] | None = None) -> None:
        """A drive setpoint: `pos` deg, `vel` deg/s or `torq` N·m for `joints` (all when None)."""
        d = self.part(name)
        if mode not in HW_MODES:
            raise CommandError(f"{name}: unknown mode {mode!r}; modes: {', '.join(HW_MODES)}")
        idx = np.arange(d.part.dof) if joints is None else np.asarray(joints)
        values = np.asarray(values, float).reshape(-1)
        if idx.ndim != 1 or idx.size == 0 or not np.issubdtype(idx.dtype, np.integer) \
                or (idx < 0).any() or (idx >= d.part.dof).any() or len(set(idx.tolist())) != idx.size:
            raise CommandError(f"{name}: joints {list(np.asarray(joints).tolist())} are not distinct "
                               f"indices in 0..{d.part.dof - 1}")
        if values.size != idx.size:
            raise CommandError(f"{name}: {values.size} values for {idx.size} joints")
        if not np.isfinite(values).all():
            raise CommandError(f"{name}: non-finite value in {values.tolist()}")
        if mode == "pos":
            lo, hi = d.part.lower[idx], d.part.upper[idx]
            bad = (values < lo) | (values > hi)
            limit, target = (lo, hi), np.radians(values)
        elif mode == "vel":
            vmax = np.degrees(d.max_vel[idx])
            bad = np.abs(values) > vmax
            limit, target = (-vmax, vmax), np.radians(values)
        else:
            bad = np.abs(values) > d.max_torque[idx]
            limit, target = (-d.max_torque[idx], d.max_torque[idx]), values
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise CommandError(f"{name}: joint {int(idx[k])} ({d.part.joints[idx[k]].name}) {mode} "
                               f"{values[k]:g} outside [{limit[0][k]:g}, {limit[1][k]:g}]")
        for k, i in enumerate(idx):
            d.modes[i] = mode
            self._set_drive(d.dofs[i], d.joints[i], mode, target[k])
        self._actuate()

    def _set_drive(self, dof: int, joint: dart.dynamics.Joint, mode: str, target: float) -> None:
        self._servo[dof] = mode == "pos"
        self._target[dof] = target
        joint.setActuatorType(dart.dynamics.ActuatorType.FORCE if mode == "torq"
                              else dart.dynamics.ActuatorType.SERVO)

    def _actuate(self) -> None:
        """Actuator commands: the servo law's velocity for `pos` joints, the setpoint for the rest."""
        servo = self.servo_gain * (self._target - self.skel.getPositions())
        self.skel.setCommands(np.where(self._servo, np.clip(servo, -self._vmax, self._vmax), self._target))

    def step(self, n: int = 1) -> None:
        """Advances n time steps; the servo and the paint check run on the world's frame count, so
        the outcome does not depend on how the steps are split into calls."""
        for _ in range(n):
            phase = self.world.getSimFrames() % CONTROL_STEPS
            if phase == 0:
                self._actuate()
            self.world.step(False)                     # keep the commands: DART resets them otherwise
            if phase == CONTROL_STEPS - 1 and self.wall:
                self._paint()

    def _paint(self) -> None:
        before = len(self.wall.order)
        self.wall.paint_path(self.painting_points()[None])
        for i in self.wall.order[before:]:
            self._squares[i].getVisualAspect().setRGB(np.array(self.wall.spec.painted_colour) / 255.0)

    # -- objects -----------------------------------------------------------------------------------
    def set_pose(self, name: str, xyz: np.ndarray, rpy_deg: np.ndarray | None = None) -> None:
        """Puts a free object at `xyz` (m, root frame), turned to `rpy_deg` (roll about x, pitch
        about y, yaw about z, fixed axes, degrees) or, without it, keeping its orientation."""
        xyz = np.asarray(xyz, float).reshape(-1)
        if xyz.size != 3 or not np.isfinite(xyz).all():
            raise CommandError(f"set pose {name}: needs 3 finite numbers (m), got {xyz.tolist()}")
        if rpy_deg is not None:
            rpy_deg = np.asarray(rpy_deg, float).reshape(-1)
            if rpy_deg.size != 3 or not np.isfinite(rpy_deg).all():
                raise CommandError(f"set pose {name}: roll pitch yaw must be 3 finite numbers (deg), "
                                   f"got {rpy_deg.tolist()}")
        f = self.obj(name)
        if name in self.held:
            raise CommandError(f"{name} is held by {self.held[name]}; detach it first")
        self._place(f, xyz, self.orientation(name) if rpy_deg is None else rpy_deg)

    @staticmethod
    def _place(f: dart.dynamics.SimpleFrame, xyz: np.ndarray, rpy_deg: np.ndarray) -> None:
        pose = dart.math.Isometry3.Identity()
        pose.set_rotation(Rotation.from_euler("xyz", rpy_deg, degrees=True).as_matrix())
        pose.set_translation(xyz)
        f.setRelativeTransform(pose)

    def pose(self, name: str) -> np.ndarray:
        """Object position (m, root frame)."""
        return self.obj(name).getWorldTransform().translation()

    def orientation(self, name: str) -> np.ndarray:
        """Object roll pitch yaw (deg, fixed axes x y z, as `set_pose` takes them) in the root frame."""
        return Rotation.from_matrix(self.obj(name).getWorldTransform().rotation()).as_euler("xyz", degrees=True)

    def attach(self, name: str, part: str) -> None:
        """Puts the object in the part's hand at its grip offset from the tool point."""
        f, d = self.obj(name), self.part(part)
        if name in self.held:
            raise CommandError(f"{name} is already held by {self.held[name]}")
        f.setParentFrame(d.tool)
        grip = dart.math.Isometry3.Identity()
        grip.set_translation(np.array(self.grips[name], float))
        f.setRelativeTransform(grip)
        self.held[name] = part

    def detach(self, name: str) -> None:
        """Leaves the object where it is, in the world frame."""
        f = self.obj(name)
        if name not in self.held:
            raise CommandError(f"{name} is not held")
        world_pose = f.getWorldTransform()
        f.setParentFrame(dart.dynamics.Frame.World())
        f.setRelativeTransform(world_pose)
        del self.held[name]

    # -- rendering ---------------------------------------------------------------------------------
    def _visuals(self) -> list[tuple[dart.dynamics.Frame, str, np.ndarray, bool]]:
        """(frame, kind, size, static) of every renderable shape: links no joint moves and the wall
        squares are static; objects are not (they can be moved or held)."""
        frames = [(sn, b.getNumDependentGenCoords() == 0) for b in self.skel.getBodyNodes()
                  for sn in b.getShapeNodes() if sn.hasVisualAspect()]
        frames += [(f, True) for f in self._squares] + [(f, False) for f in self.objects.values()]
        out = []
        for f, static in frames:
            shape = f.getShape()
            kind = _SHAPES.get(shape.getType())
            if kind is not None:
                size = {"box": lambda: shape.getSize(), "sphere": lambda: np.array([shape.getRadius()]),
                        "cylinder": lambda: np.array([shape.getRadius(), shape.getHeight()])}[kind]()
                out.append((f, kind, np.array(size), static))
        return out

    def primitives(self) -> list[Primitive]:
        """Every visual primitive shape of robot and scene, posed in the root frame, for the camera."""
        out = []
        for f, kind, size, static in self._shapes:
            r, g, b = (int(c) for c in np.rint(np.asarray(f.getVisualAspect().getRGB()) * 255))
            out.append(Primitive(kind, size, f.getWorldTransform().matrix(), (r, g, b), static))
        return out

    def camera_mount(self) -> np.ndarray | None:
        """Root ← optical frame of the scene's camera body, when the robot has one."""
        body = self.skel.getBodyNode(self.scene.camera.frame) if self.scene.camera.position is None else None
        return body.getWorldTransform().matrix() if body is not None else None
