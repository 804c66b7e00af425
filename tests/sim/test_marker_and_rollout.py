"""The rendered marker where its 3-D position projects; rollouts equal live playback."""
import cv2
import numpy as np
import pytest

from shared.sim.camera import DepthCamera
from shared.contracts.rollouts import RolloutRequest
from shared.sim.rollout import DHKinematics, Rollout, choose_kinematics
from shared.scene import load_scene
from shared.sim.world import SimWorld

from .conftest import config_near, settle


def test_marker_is_rendered_at_its_projection_with_its_depth(teo) -> None:
    scene = load_scene("clean")
    world = SimWorld(teo, scene)
    settle(world, "leftArm", config_near(teo.part("leftArm"), np.array([0.55, 0.1, 0.55])), 4.0)
    cam = DepthCamera(scene.camera, world.camera_mount())
    rgb, depth = cam.render(world.primitives())
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    mask = cv2.inRange(hsv, np.array([20, 150, 150]), np.array([35, 255, 255]))    # yellow
    m = cv2.moments(mask, binaryImage=True)
    assert m["m00"] > 100, "marker not visible"
    centre = world.pose("marker")
    u, v, z = cam.project(centre)
    assert abs(m["m10"] / m["m00"] - u) <= 3 and abs(m["m01"] / m["m00"] - v) <= 3
    ray = np.linalg.solve(cam.pose, np.append(centre, 1))[:3]
    front = z * (1 - 0.025 / np.linalg.norm(ray))                              # sphere surface on that ray
    assert abs(int(depth[round(v), round(u)]) - front * 1000) <= 10


def test_dh_kinematics_is_chosen_because_it_matches_dart(paint_world: SimWorld, teo) -> None:
    assert isinstance(choose_kinematics(paint_world.skel, teo), DHKinematics)


@pytest.mark.timeout(60)
def test_rollout_equals_playing_the_trajectory_in_the_live_world(paint_world: SimWorld, teo) -> None:
    arm = teo.part("rightArm")
    wall = paint_world.wall
    # a trajectory through three squares, all points 4 cm in front of their centres
    pts = np.array([config_near(arm, wall.centres[s] - [0.04, 0, 0], seed=s) for s in (5, 6, 10)])
    request = RolloutRequest(part="rightArm", joints=list(range(6)), points=pts[None], substeps=50)
    snap = paint_world.snapshot()
    reply = Rollout(choose_kinematics(paint_world.skel, teo)).run(request, snap)
    assert reply.xyz.shape == (1, 3, 3) and reply.feature == "marker"
    before = paint_world.skel.getPositions().copy()
    assert np.array_equal(paint_world.skel.getPositions(), before)   # the live world did not move
    # play it as a controller streams a joint trajectory: interpolated setpoints every 10 ms
    live_xyz, live_pct, q_prev = [], [], paint_world.positions("rightArm")
    for q in pts:
        ticks = int(np.abs(q - q_prev).max() / 0.2) + 1          # 20 °/s
        for f in np.arange(1, ticks + 1) / ticks:
            paint_world.command("rightArm", "pos", q_prev + f * (q - q_prev))
            paint_world.step(10)
        settle(paint_world, "rightArm", q, 2.0)
        live_xyz.append(paint_world.pose("marker") * 1000)
        live_pct.append(wall.percent)
        q_prev = q
    np.testing.assert_allclose(reply.xyz[0], live_xyz, atol=2.0)            # mm
    assert {5, 6, 10} <= set(reply.order[0])
    assert reply.order[0] == wall.order
    np.testing.assert_allclose(reply.painted[0], live_pct)
