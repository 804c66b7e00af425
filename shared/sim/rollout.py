"""Kinematic rollouts for the planner: joint trajectories → feature trajectories (EC fitness).

A rollout runs on a snapshot of the live world (joint positions, what each hand holds, object
positions, the wall's geometry) and never touches the live simulation. Each trajectory starts
from the snapshot pose with a clean wall; between consecutive points the arm moves by linear
joint interpolation (`substeps` samples per segment), and the wall is painted along the way.
Tool points come from the numpy DH chain (`shared.robot.fk_batch`, vectorized over the whole
batch) when it matches the DART skeleton, else from a clone of the DART skeleton; the wall is
painted for the whole batch at once (`PaintWall.paint_batch`, the live world's rule).
"""
from __future__ import annotations

import threading
from dataclasses import dataclass

import dartpy as dart
import numpy as np

from shared.contracts.rollouts import RolloutReply, RolloutRequest
from shared.robot import fk_batch
from shared.robot.model import Robot
from shared.scene import PaintWall, WallSpec

MAX_SAMPLES = 5_000_000          # B·T·substeps per request: bounds one request's memory and time


@dataclass(frozen=True)
class Snapshot:
    """What a rollout needs of the live world, copied under the world's lock."""
    robot: Robot
    positions: dict[str, np.ndarray]        # part → deg
    held: dict[str, str]                    # object → part
    objects: dict[str, np.ndarray]          # object → position (m), for objects nobody holds
    wall: WallSpec | None
    grips: dict[str, tuple[float, float, float]]   # object → offset from the tool point, tool frame


class DartKinematics:
    """Tool points from a private clone of the DART skeleton (a Python loop over configurations)."""

    def __init__(self, skeleton: dart.dynamics.Skeleton, robot: Robot) -> None:
        self.skel = skeleton.clone()
        self._lock = threading.Lock()
        self._parts = {n: (np.array([self.skel.getJoint(j.name).getIndexInSkeleton(0)
                                     for j in p.joints]), self.skel.getBodyNode(p.tool_link))
                       for n, p in robot.parts.items()}

    def tool_points(self, part: str, q_deg: np.ndarray, offsets=((0.0, 0.0, 0.0),)) -> np.ndarray:
        """(N, M, 3) root-frame positions of M `offsets` (tool frame) at N configurations (deg)."""
        dofs, tool = self._parts[part]
        poses = []
        with self._lock:
            for q in np.radians(q_deg):
                self.skel.setPositions(dofs, q)
                poses.append(tool.getWorldTransform().matrix())
        return _offset_points(np.array(poses), offsets)


class DHKinematics:
    """Tool points from the robot file's DH chain, vectorized over the batch."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    def tool_points(self, part: str, q_deg: np.ndarray, offsets=((0.0, 0.0, 0.0),)) -> np.ndarray:
        """(N, M, 3) root-frame positions of M `offsets` (tool frame) at N configurations (deg)."""
        return _offset_points(fk_batch(self.robot.part(part), q_deg), offsets)


def _offset_points(poses: np.ndarray, offsets) -> np.ndarray:
    """(N, M, 3): M tool-frame offsets seen from the root at N tool poses (N, 4, 4)."""
    offsets = np.asarray(offsets, float).reshape(-1, 3)
    return poses[:, None, :3, 3] + np.einsum("nij,mj->nmi", poses[:, :3, :3], offsets)


def choose_kinematics(skeleton: dart.dynamics.Skeleton, robot: Robot, samples: int = 50,
                      tolerance: float = 1e-6) -> DHKinematics | DartKinematics:
    """The DH chain when it gives DART's tool points (within `tolerance` m) everywhere it was tried."""
    dart_kin, dh = DartKinematics(skeleton, robot), DHKinematics(robot)
    rng = np.random.default_rng(0)
    for name, part in robot.parts.items():
        q = rng.uniform(part.lower, part.upper, (samples, part.dof))
        if np.abs(dart_kin.tool_points(name, q) - dh.tool_points(name, q)).max() > tolerance:
            return dart_kin
    return dh


class Rollout:
    """Runs rollout requests against a snapshot; pure computation, no bus."""

    def __init__(self, kinematics: DHKinematics | DartKinematics) -> None:
        self.kin = kinematics

    def run(self, req: RolloutRequest, snap: Snapshot) -> RolloutReply:
        part = self._check(req, snap)
        start = snap.positions[req.part] if req.start is None else np.asarray(req.start, float)
        B, T, _ = req.points.shape
        full = np.broadcast_to(start, (B, T, part.dof)).copy()
        full[:, :, req.joints] = req.points
        seq = np.concatenate([np.broadcast_to(start, (B, 1, part.dof)), full], axis=1)
        frac = np.arange(1, req.substeps + 1) / req.substeps                       # (S,)
        path = seq[:, :-1, None] + (seq[:, 1:, None] - seq[:, :-1, None]) * frac[:, None]
        # the part paints with what it holds, else with its tool point; one FK pass gives both the
        # brush (offset 0) and, when it differs, the feature (offset 1), at the start pose too
        held = next((o for o, p in snap.held.items() if p == req.part), None)
        feature = req.feature or held or "tool"
        brush_offset = snap.grips[held] if held else (0.0, 0.0, 0.0)
        offsets = [brush_offset, (0.0, 0.0, 0.0)] if feature == "tool" and held else [brush_offset]
        q = np.concatenate([start[None], path.reshape(-1, part.dof)])
        points = self.kin.tool_points(req.part, q, offsets)                       # (1 + B·T·S, M, 3)
        brush = points[1:, 0].reshape(B, T, req.substeps, 3)
        if feature in ("tool", held):
            xyz = points[1:, -1].reshape(B, T, req.substeps, 3)[:, :, -1]
        else:
            xyz = np.broadcast_to(self._fixed_point(feature, snap), (B, T, 3))
        painted, order = np.zeros((B, T)), [[] for _ in range(B)]
        if snap.wall is not None:
            moving = np.concatenate([np.broadcast_to(points[0, 0], (B, 1, 3)), brush.reshape(B, -1, 3)], axis=1)
            still = self._other_painters(req.part, snap)
            percent, order = PaintWall(snap.wall).paint_batch(moving[:, :, None], still)
            painted = percent[:, 1:].reshape(B, T, req.substeps)[:, :, -1]
        return RolloutReply(xyz=np.ascontiguousarray(xyz) * 1000.0, painted=painted, order=order,
                            feature=feature)

    @staticmethod
    def _check(req: RolloutRequest, snap: Snapshot):
        try:
            part = snap.robot.part(req.part)
        except KeyError as exc:
            raise ValueError(f"rollout: {exc.args[0]}") from None
        pts = np.asarray(req.points)
        if pts.ndim != 3 or pts.shape[2] != len(req.joints) or pts.shape[0] * pts.shape[1] == 0:
            raise ValueError(f"rollout: points must have shape (B, T, {len(req.joints)}) for joints "
                             f"{req.joints}, got {pts.shape}")
        if len(set(req.joints)) != len(req.joints) or any(not 0 <= j < part.dof for j in req.joints):
            raise ValueError(f"rollout: joints {req.joints} must be distinct indices in 0..{part.dof - 1}")
        if not 1 <= req.substeps <= 1000 or pts.shape[0] * pts.shape[1] * req.substeps > MAX_SAMPLES:
            raise ValueError(f"rollout: substeps {req.substeps} must be 1..1000 and B·T·substeps "
                             f"≤ {MAX_SAMPLES}")
        if not np.isfinite(pts).all():
            raise ValueError("rollout: points contain NaN or inf")
        lo, hi = part.lower[req.joints], part.upper[req.joints]
        bad = np.argwhere((pts < lo) | (pts > hi))
        if bad.size:
            b, t, j = bad[0]
            raise ValueError(f"rollout: points[{b}, {t}, {j}] = {pts[b, t, j]:g} deg is outside "
                             f"{part.joints[req.joints[j]].name} [{lo[j]:g}, {hi[j]:g}]")
        if req.start is not None:
            s = np.asarray(req.start, float)
            if s.shape != (part.dof,) or not np.isfinite(s).all() or ((s < part.lower) | (s > part.upper)).any():
                raise ValueError(f"rollout: start must be {part.dof} finite in-limit degrees, got {s.tolist()}")
        if req.feature not in ("", "tool") and req.feature not in snap.objects and req.feature not in snap.held:
            raise ValueError(f"rollout: unknown feature {req.feature!r}; use 'tool' or one of "
                             f"{sorted({*snap.objects, *snap.held})}")
        return part

    def _fixed_point(self, obj: str, snap: Snapshot) -> np.ndarray:
        if obj in snap.held:                                       # held by another, still part
            holder = snap.held[obj]
            return self.kin.tool_points(holder, snap.positions[holder][None], [snap.grips[obj]])[0, 0]
        return snap.objects[obj]

    def _other_painters(self, part: str, snap: Snapshot) -> np.ndarray:
        """(K, 3): the still parts' brushes (held object, else tool point)."""
        holding = {p: o for o, p in snap.held.items()}
        return np.array([self.kin.tool_points(n, snap.positions[n][None],
                                              [snap.grips[holding[n]] if n in holding else (0, 0, 0)])[0, 0]
                         for n in snap.robot.parts if n != part]).reshape(-1, 3)


