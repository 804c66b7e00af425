"""The URDF in DART and the numpy DH chain agree: same tool pose, same link frames."""
from __future__ import annotations

import numpy as np
import pytest

from shared.robot import Robot, fk, fk_batch, link_frames, load_robot
from shared.robot.urdf import link_name

from .conftest import dart_skeleton


def _rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1.0, 1.0)))


@pytest.mark.parametrize("name, part", [("teo", "leftArm"), ("teo", "rightArm"), ("planar3", "arm")])
def test_dart_urdf_matches_dh_at_random_configurations(name: str, part: str) -> None:
    robot = load_robot(name)
    arm = robot.part(part)
    skel = dart_skeleton(robot)
    dofs = [skel.getJoint(j.name).getIndexInSkeleton(0) for j in arm.joints]
    tool = skel.getBodyNode(arm.tool_link)
    bodies = [skel.getBodyNode(link_name(j)) for j in arm.joints]
    rng = np.random.default_rng(4)
    Q = rng.uniform(arm.lower, arm.upper, size=(100, arm.dof))
    for q in Q:
        positions = np.zeros(skel.getNumDofs())
        positions[dofs] = np.radians(q)
        skel.setPositions(positions)
        T_dh = fk(arm, q)
        T_dart = tool.getWorldTransform().matrix()
        assert np.linalg.norm(T_dart[:3, 3] - T_dh[:3, 3]) < 1e-3, q
        assert _rotation_angle(T_dart[:3, :3], T_dh[:3, :3]) < 1e-3, q
        for frame, body in zip(link_frames(arm, q), bodies):
            assert np.allclose(body.getWorldTransform().matrix(), frame, atol=1e-9), (body.getName(), q)


@pytest.mark.parametrize("part, y", [("leftArm", 0.3469), ("rightArm", -0.3469)])
def test_teo_tool_point_at_zero(teo: Robot, part: str, y: float) -> None:
    T = fk(teo.part(part), np.zeros(6))
    assert np.allclose(T[:3, 3], [0.0, y, -0.2333], atol=1e-3)
    # the Lacquey fetch frame points its z axis down along the hanging arm
    assert np.allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)


def test_teo_joint_axes_follow_the_mechanics(teo: Robot) -> None:
    """At q = 0 TEO's arm axes are y, x, z, y, z, y in the root frame (TEO.md §2)."""
    frames = link_frames(teo.part("leftArm"), np.zeros(6))
    expected = np.array([[0, 1, 0], [1, 0, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1], [0, 1, 0]])
    assert np.allclose(np.abs(frames[:-1, :3, 2]), expected, atol=1e-9)


def test_dart_dof_order_follows_the_control_board(teo: Robot) -> None:
    skel = dart_skeleton(teo)
    for arm in teo.parts.values():
        idx = [skel.getJoint(j.name).getIndexInSkeleton(0) for j in arm.joints]
        assert idx == sorted(idx) and idx == list(range(idx[0], idx[0] + arm.dof))


@pytest.mark.parametrize("part", ["leftArm", "rightArm"])
def test_fk_batch_equals_fk(teo: Robot, part: str) -> None:
    arm = teo.part(part)
    Q = np.random.default_rng(1).uniform(arm.lower, arm.upper, size=(64, arm.dof))
    batched = fk_batch(arm, Q)
    assert batched.shape == (64, 4, 4)
    assert np.allclose(batched, np.stack([fk(arm, q) for q in Q]), atol=1e-12)


def test_planar3_reaches_as_a_planar_arm(planar3: Robot) -> None:
    arm = planar3.part("arm")
    assert np.allclose(fk(arm, [0, 0, 0])[:3, 3], [0.95, 0.0, 0.5])
    assert np.allclose(fk(arm, [90, 0, 0])[:3, 3], [0.0, 0.0, 1.45])
    assert np.allclose(fk(arm, [0, 90, -90])[:3, 3], [0.60, 0.0, 0.85])


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((2, 6)), np.array([0, 0, np.nan, 0, 0, 0])])
def test_fk_rejects_wrong_shape_or_nan(teo: Robot, bad: np.ndarray) -> None:
    with pytest.raises(ValueError, match="leftArm"):
        fk(teo.part("leftArm"), bad)


def test_fk_batch_rejects_wrong_width(teo: Robot) -> None:
    with pytest.raises(ValueError, match=r"\(B, 6\)"):
        fk_batch(teo.part("leftArm"), np.zeros((3, 5)))


def test_fk_batch_equals_fk_for_general_dh_rows() -> None:
    """Rows with any α (not only 0 / ±90°), and non-zero d and a, in one chain."""
    from shared.robot import DHLink, Joint, Part, pose_to_matrix

    rng = np.random.default_rng(11)
    alphas = [30.0, -90.0, 90.0, 0.0, -135.0, 270.0, 180.0]
    links = tuple(DHLink(offset=float(rng.uniform(-180, 180)), d=float(rng.uniform(-0.3, 0.3)),
                         a=float(rng.uniform(-0.3, 0.3)), alpha=al) for al in alphas)
    part = Part(name="general", joints=tuple(Joint(f"j{i}", -180.0, 180.0) for i in range(len(links))),
                base=pose_to_matrix([0.1, -0.2, 0.3, 0.4, -0.5, 0.6]), links=links,
                tool=pose_to_matrix([0.0, 0.05, 0.1, -0.3, 0.2, 0.1]))
    Q = rng.uniform(-180, 180, size=(32, part.dof))
    assert np.allclose(fk_batch(part, Q), np.stack([fk(part, q) for q in Q]), atol=1e-12)
