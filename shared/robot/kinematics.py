"""Forward kinematics, Jacobian and inverse kinematics of a `Part` from its DH chain.

Semantics follow KDL as TEO's controller uses it: root → H0 → one `Frame::DH(A, α, D, θ)`
per link with θ = q + offset (standard DH) → HN. Joint values are in degrees at the API, as
on TEO's control boards; Jacobians are per radian (SI), so `J @ qdot_rad` is a twist.
Cartesian poses are `[x, y, z, rx, ry, rz]`: metres plus a scaled axis-angle in radians.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .loader import dh_matrix
from .model import Part


def _as_q(part: Part, q_deg: np.ndarray, batched: bool) -> np.ndarray:
    q = np.asarray(q_deg, dtype=float)
    if (batched and (q.ndim != 2 or q.shape[1] != part.dof)) or (not batched and q.shape != (part.dof,)):
        want = f"(B, {part.dof})" if batched else f"({part.dof},)"
        raise ValueError(f"{part.name}: joint values must have shape {want}, got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{part.name}: joint values must be finite, got {q.tolist() if q.size < 50 else 'NaN/inf'}")
    return q


def link_frames(part: Part, q_deg: np.ndarray) -> np.ndarray:
    """Root-frame poses (n + 1, 4, 4): the frame of each joint (z on its axis), then the tool.

    Frame i is DH frame i−1 turned by q_i, which is also the URDF link frame of joint i.
    """
    q = _as_q(part, q_deg, batched=False)
    frames = np.empty((part.dof + 1, 4, 4))
    T = part.base.copy()
    for i, (link, qi) in enumerate(zip(part.links, q)):
        c, s = np.cos(np.radians(qi)), np.sin(np.radians(qi))
        Rz = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
        frames[i] = T @ Rz
        T = T @ dh_matrix(qi + link.offset, link.d, link.a, link.alpha)
    frames[-1] = T @ part.tool
    return frames


def fk(part: Part, q_deg: np.ndarray) -> np.ndarray:
    """Tool pose (4×4) in the root frame at joint values q (degrees)."""
    q = _as_q(part, q_deg, batched=False)
    T = part.base.copy()
    for link, qi in zip(part.links, q):
        T = T @ dh_matrix(qi + link.offset, link.d, link.a, link.alpha)
    return T @ part.tool


def fk_batch(part: Part, Q_deg: np.ndarray) -> np.ndarray:
    """Tool poses (B, 4, 4) for a batch of joint vectors (B, n), vectorized over B.

    Multiplies by each DH factor column-wise and skips the terms a row makes zero (d = 0,
    a = 0, α = 0 or ±90°, the common case), so each joint costs a handful of (B, 3) array
    operations instead of a dense 4×4 matmul.
    """
    Q = _as_q(part, Q_deg, batched=True)
    B = Q.shape[0]
    theta = np.radians(Q + np.array([lk.offset for lk in part.links]))
    C, S = np.cos(theta), np.sin(theta)
    x, y, z, p = (np.repeat(part.base[None, :3, k], B, axis=0) for k in range(4))
    for i, lk in enumerate(part.links):
        c, s = C[:, i:i + 1], S[:, i:i + 1]
        x, y = c * x + s * y, c * y - s * x          # RotZ(θ)
        if lk.d:
            p = p + lk.d * z
        if lk.a:
            p = p + lk.a * x
        if lk.alpha % 180 == 90:                      # RotX(±90°): y, z = ±z, ∓y exactly
            sa = 1.0 if lk.alpha % 360 == 90 else -1.0
            y, z = sa * z, -sa * y
        elif lk.alpha % 360:
            ca, sa = np.cos(np.radians(lk.alpha)), np.sin(np.radians(lk.alpha))
            y, z = ca * y + sa * z, ca * z - sa * y
    out = np.empty((B, 4, 4))
    out[:, :3, 0], out[:, :3, 1], out[:, :3, 2], out[:, :3, 3] = x, y, z, p
    out[:, 3] = (0.0, 0.0, 0.0, 1.0)
    return out @ part.tool


def jacobian(part: Part, q_deg: np.ndarray) -> np.ndarray:
    """Geometric Jacobian (6, n) of the tool point in the root frame: rows vx vy vz wx wy wz, per rad."""
    frames = link_frames(part, q_deg)
    p_tool = frames[-1, :3, 3]
    z = frames[:-1, :3, 2]
    o = frames[:-1, :3, 3]
    return np.vstack([np.cross(z, p_tool - o).T, z.T])


def pose_error(T_current: np.ndarray, T_target: np.ndarray) -> np.ndarray:
    """6-vector [dp, dθ] taking T_current to T_target, both parts in the root frame."""
    dp = T_target[:3, 3] - T_current[:3, 3]
    dR = T_target[:3, :3] @ T_current[:3, :3].T
    return np.concatenate([dp, Rotation.from_matrix(dR).as_rotvec()])


@dataclass(frozen=True)
class IKResult:
    """Outcome of `ik`; `q_deg` is always within limits, `converged` says if it reaches the target."""
    q_deg: np.ndarray
    converged: bool
    position_error: float      # m
    orientation_error: float   # rad
    iterations: int


def ik(part: Part, target: np.ndarray, q0_deg: np.ndarray | None = None, *,
       tol_position: float = 1e-5, tol_orientation: float = 1e-4, damping: float = 1e-3,
       max_iterations: int = 100, restarts: int = 8, orientation_weight: float = 0.5,
       seed: int = 0) -> IKResult:
    """Damped-least-squares position + orientation IK that never leaves the joint limits.

    Each step solves (JᵀWJ + λ²I) dq = JᵀW e with λ² = ½·eᵀWe + damping² (Sugihara's
    Levenberg–Marquardt choice: heavy damping far away and near singularities, Gauss–Newton
    speed close to the target) and clamps q into the soft limits, so a limit-bound joint stays
    put while the others make up for it. If it stalls (a clamp can trap it) it restarts from
    random in-limit seeds, deterministically, and returns the best attempt.
    `orientation_weight=0` asks for the position only (arms with fewer than 6 joints).
    """
    T_t = np.asarray(target, dtype=float)
    if T_t.shape != (4, 4) or not np.all(np.isfinite(T_t)):
        raise ValueError(f"{part.name}: IK target must be a finite 4×4 transform, got shape {T_t.shape}")
    lo, hi = part.lower, part.upper
    q0 = np.zeros(part.dof) if q0_deg is None else _as_q(part, q0_deg, batched=False)
    w = np.array([1.0, 1.0, 1.0] + [orientation_weight] * 3)
    weigh_o = float(orientation_weight > 0)
    rng = np.random.default_rng(seed)
    best: IKResult | None = None
    total = 0
    for attempt in range(restarts + 1):
        q = np.clip(q0, lo, hi) if attempt == 0 else rng.uniform(lo, hi)   # degrees, always in limits
        for _ in range(max_iterations):
            total += 1
            e = pose_error(fk(part, q), T_t)
            ep, eo = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
            if best is None or ep + eo * weigh_o < best.position_error + best.orientation_error * weigh_o:
                ok = ep <= tol_position and (eo <= tol_orientation or not weigh_o)
                best = IKResult(q.copy(), ok, ep, eo, total)
            if best.converged:
                return best
            J = jacobian(part, q)
            JW = J.T * w
            lam2 = 0.5 * float(e @ (w * e)) + damping ** 2
            dq = np.degrees(np.linalg.solve(JW @ J + lam2 * np.eye(part.dof), JW @ e))
            q_next = np.clip(q + dq, lo, hi)
            if np.max(np.abs(q_next - q)) < 1e-9:
                break                                        # stalled against a limit
            q = q_next
    assert best is not None
    return IKResult(best.q_deg, best.converged, best.position_error, best.orientation_error, total)


def pose_to_matrix(pose: np.ndarray) -> np.ndarray:
    """[x, y, z, rx, ry, rz] (m, scaled axis-angle in rad) → 4×4."""
    v = np.asarray(pose, dtype=float)
    if v.shape != (6,) or not np.all(np.isfinite(v)):
        raise ValueError(f"a Cartesian pose is 6 finite numbers [x y z rx ry rz], got {v.tolist()}")
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(v[3:]).as_matrix()
    T[:3, 3] = v[:3]
    return T


def matrix_to_pose(T: np.ndarray) -> np.ndarray:
    """4×4 → [x, y, z, rx, ry, rz] (m, scaled axis-angle in rad, angle in [0, π])."""
    M = np.asarray(T, dtype=float)
    if M.shape != (4, 4):
        raise ValueError(f"expected a 4×4 transform, got shape {M.shape}")
    return np.concatenate([M[:3, 3], Rotation.from_matrix(M[:3, :3]).as_rotvec()])
