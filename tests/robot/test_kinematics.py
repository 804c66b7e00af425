"""Jacobian, damped-least-squares IK and TEO's Cartesian pose convention."""
from __future__ import annotations

import numpy as np
import pytest

from shared.robot import Robot, fk, ik, jacobian, matrix_to_pose, pose_error, pose_to_matrix

from .conftest import dart_skeleton


def test_jacobian_matches_finite_differences(teo: Robot) -> None:
    arm = teo.part("leftArm")
    q = np.array([10.0, 20.0, -15.0, 40.0, 5.0, -30.0])
    J = jacobian(arm, q)
    h = 1e-6
    for i in range(arm.dof):
        dq = np.zeros(arm.dof)
        dq[i] = np.degrees(h)
        numeric = pose_error(fk(arm, q), fk(arm, q + dq)) / h
        assert np.allclose(J[:, i], numeric, atol=1e-5), i


def test_jacobian_matches_dart(teo: Robot) -> None:
    arm = teo.part("rightArm")
    skel = dart_skeleton(teo)
    dofs = [skel.getJoint(j.name).getIndexInSkeleton(0) for j in arm.joints]
    q = np.array([-30.0, -40.0, 20.0, 60.0, -10.0, 25.0])
    positions = np.zeros(skel.getNumDofs())
    positions[dofs] = np.radians(q)
    skel.setPositions(positions)
    J_dart = skel.getWorldJacobian(skel.getBodyNode(arm.tool_link))[:, dofs]   # rows: angular, then linear
    J = jacobian(arm, q)
    assert np.allclose(J[:3], J_dart[3:], atol=1e-9)
    assert np.allclose(J[3:], J_dart[:3], atol=1e-9)


@pytest.mark.parametrize("part", ["leftArm", "rightArm"])
def test_ik_reaches_reachable_poses_within_limits(teo: Robot, part: str) -> None:
    arm = teo.part(part)
    rng = np.random.default_rng(7)
    margin = 5.0                              # keep targets a little inside the limits
    for _ in range(15):
        q_true = rng.uniform(arm.lower + margin, arm.upper - margin)
        target = fk(arm, q_true)
        result = ik(arm, target, q0_deg=np.zeros(arm.dof))
        assert result.converged, (q_true, result)
        assert np.all(result.q_deg >= arm.lower - 1e-9) and np.all(result.q_deg <= arm.upper + 1e-9)
        err = pose_error(fk(arm, result.q_deg), target)
        assert np.linalg.norm(err[:3]) < 1e-4 and np.linalg.norm(err[3:]) < 1e-3


def test_ik_from_nearby_seed_stays_near(teo: Robot) -> None:
    """A small Cartesian step (as `movj` makes) is solved close to the current posture."""
    arm = teo.part("leftArm")
    q0 = np.array([20.0, 10.0, 10.0, 50.0, 0.0, -20.0])
    target = fk(arm, q0)
    target[2, 3] += 0.02
    result = ik(arm, target, q0)
    assert result.converged and result.iterations < 50
    assert np.max(np.abs(result.q_deg - q0)) < 10.0


def test_ik_reports_an_unreachable_target(teo: Robot) -> None:
    arm = teo.part("leftArm")
    target = pose_to_matrix([1.5, 0.3469, 0.5, 0.0, 0.0, 0.0])      # 1.5 m ahead: out of reach
    result = ik(arm, target, np.zeros(6), restarts=1, max_iterations=50)
    assert not result.converged
    assert result.position_error > 0.5
    assert np.all(result.q_deg >= arm.lower) and np.all(result.q_deg <= arm.upper)


def test_ik_respects_limits_when_target_needs_more(planar3: Robot) -> None:
    """Reachable only with the shoulder beyond +120°: IK stays at the limit and says it missed."""
    arm = planar3.part("arm")
    q_outside = np.array([150.0, 0.0, 0.0])
    result = ik(arm, fk(arm, q_outside), np.zeros(3), restarts=2)
    assert result.q_deg[0] <= arm.upper[0] + 1e-9
    assert not result.converged


def test_position_only_ik_for_a_planar_arm(planar3: Robot) -> None:
    arm = planar3.part("arm")
    target = pose_to_matrix([0.5, 0.0, 0.9, 0.3, 0.2, 0.1])     # an orientation a planar arm cannot take
    assert not ik(arm, target, restarts=1).converged
    result = ik(arm, target, orientation_weight=0.0)
    assert result.converged and np.linalg.norm(fk(arm, result.q_deg)[:3, 3] - target[:3, 3]) < 1e-4


def test_ik_rejects_bad_target(teo: Robot) -> None:
    bad = np.eye(4)
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="finite 4×4"):
        ik(teo.part("leftArm"), bad)


def test_pose_roundtrip_uses_scaled_axis_angle() -> None:
    x = np.array([0.1, -0.3469, -0.2218, 0.0, np.pi / 2, 0.0])     # rotation of 90° about y
    T = pose_to_matrix(x)
    assert np.allclose(T[:3, :3], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-12)
    assert np.allclose(matrix_to_pose(T), x)
    rng = np.random.default_rng(3)
    for _ in range(20):
        v = np.concatenate([rng.normal(size=3), rng.uniform(-1, 1, 3)])
        assert np.allclose(pose_to_matrix(matrix_to_pose(pose_to_matrix(v))), pose_to_matrix(v))


def test_pose_helpers_reject_bad_shapes() -> None:
    with pytest.raises(ValueError, match="6 finite numbers"):
        pose_to_matrix([0.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="6 finite numbers"):
        pose_to_matrix([0.0, 0.0, np.inf, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="4×4"):
        matrix_to_pose(np.eye(3))
