"""The cameras of the PAINT and CLEAN scenes: aimed so the whole wall / the wiped circle is in view,
and the tracker configs' extrinsics are the simulator's camera pose, so rendered frames come back
through the real tracker as the scene's own features."""
from __future__ import annotations

import numpy as np
import pytest

from modules.camera_tracker.config import load_config
from modules.camera_tracker.tracker import Tracker
from shared.sim.camera import DepthCamera, camera_pose
from shared.scene import CameraSpec, load_scene
from shared.sim.world import SimWorld
from tests.support import ROOT

CONFIGS = ROOT / "modules" / "camera_tracker" / "configs"
CIRCLE_CENTRE, CIRCLE_RADIUS = np.array([0.633, 0.533, 0.456]), 0.15     # apps/clean_ec.yaml, m


def _camera(world: SimWorld) -> DepthCamera:
    return DepthCamera(world.scene.camera, world.camera_mount())


def _features(tracker: Tracker, world: SimWorld, camera: DepthCamera) -> dict[str, float]:
    out: dict[str, float] = {}
    for o in tracker.process(*camera.render(world.primitives())):
        if o.valid:
            out.update(o.as_dict())
    return out


def _in_view(camera: DepthCamera, points: np.ndarray, margin: float = 10.0) -> bool:
    s = camera.spec
    uvz = np.array([camera.project(p) for p in points])
    return bool((uvz[:, 0] >= margin).all() and (uvz[:, 0] <= s.width - 1 - margin).all()
                and (uvz[:, 1] >= margin).all() and (uvz[:, 1] <= s.height - 1 - margin).all()
                and (uvz[:, 2] > s.near).all())


def test_pan_turns_the_view_left_and_tilt_turns_it_down() -> None:
    forward = camera_pose(CameraSpec(position=(0.0, 0.0, 0.0), yaw_deg=30.0, pitch_deg=20.0))[:3, 2]
    want = [np.cos(np.radians(20)) * np.cos(np.radians(30)), np.cos(np.radians(20)) * np.sin(np.radians(30)),
            -np.sin(np.radians(20))]
    np.testing.assert_allclose(forward, want, atol=1e-12)


@pytest.mark.parametrize("scene, config", [("paint_wall", "paint_wall.yaml"), ("clean", "clean.yaml")])
def test_tracker_extrinsics_are_the_simulated_camera_pose(teo, scene: str, config: str) -> None:
    world = SimWorld(teo, load_scene(scene))
    np.testing.assert_allclose(np.array(load_config(CONFIGS / config).extrinsics), _camera(world).pose, atol=1e-9)


def test_paint_camera_sees_the_whole_wall_and_measures_the_painted_share(paint_world) -> None:
    wall, camera = paint_world.wall, _camera(paint_world)
    half = wall.spec.square / 2
    corners = np.array([c + [0.0, dy, dz] for c in wall.centres for dy in (-half, half) for dz in (-half, half)])
    assert _in_view(camera, corners)
    tracker = Tracker(load_config(CONFIGS / "paint_wall.yaml"))
    assert _features(tracker, paint_world, camera)["painted"] == 0.0
    for n, square in enumerate([0, 1, 2, 3, 7, 6], start=1):       # paint by hand, as the world does
        wall.order.append(square)
        paint_world._squares[square].getVisualAspect().setRGB(np.array(wall.spec.painted_colour) / 255.0)
        seen = _features(tracker, paint_world, camera)
        centroid = 1000.0 * wall.centres[wall.order, 1:].mean(axis=0)
        # the arm hangs in front of the wall's columns 2 and 3: less than one square's share is hidden
        assert abs(seen["painted"] - wall.percent) < 100.0 / len(wall.centres), (n, seen["painted"], wall.percent)
        if n <= 2:      # from square 2 on, the hanging arm splits the painted region and the largest part is measured
            assert np.linalg.norm([seen["painted_Y"] - centroid[0], seen["painted_Z"] - centroid[1]]) < 5.0, (n, seen)


def test_clean_camera_sees_the_circle_and_measures_the_marker_in_mm(teo) -> None:
    world = SimWorld(teo, load_scene("clean"))
    camera = _camera(world)
    phase = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    circle = CIRCLE_CENTRE + CIRCLE_RADIUS * np.stack([np.zeros_like(phase), np.sin(phase), np.cos(phase)], axis=1)
    assert _in_view(camera, circle, margin=40.0)
    tracker = Tracker(load_config(CONFIGS / "clean.yaml"))
    world.detach("marker")
    for point in circle:
        world.set_pose("marker", point)
        seen = _features(tracker, world, camera)
        assert np.linalg.norm([seen[c] for c in "XYZ"] - 1000.0 * point) < 5.0, (point, seen)
