"""The ray-cast RGB-D camera against OpenCV colour segmentation (no DART needed here)."""
import dataclasses

import cv2
import numpy as np

from shared.sim.camera import DepthCamera, Primitive
from shared.scene import CameraSpec


def _at(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _blob(rgb: np.ndarray, colour: tuple[int, int, int]) -> tuple[float, float, int]:
    mask = cv2.inRange(rgb, np.array(colour) - 10, np.array(colour) + 10)
    m = cv2.moments(mask, binaryImage=True)
    return m["m10"] / m["m00"], m["m01"] / m["m00"], int(m["m00"])


def test_sphere_projects_where_pinhole_says_with_right_depth() -> None:
    cam = DepthCamera(CameraSpec(position=(0.0, 0.0, 0.7), pitch_deg=20.0))
    centre = np.array([0.7, 0.12, 0.35])
    yellow = (255, 220, 0)
    rgb, depth = cam.render([Primitive("sphere", np.array([0.03]), _at(*centre), yellow)])
    assert rgb.shape == (480, 640, 3) and depth.dtype == np.uint16
    u, v, z = cam.project(centre)
    bu, bv, area = _blob(rgb, yellow)
    assert abs(bu - u) <= 3 and abs(bv - v) <= 3 and area > 200
    # the depth at the centre pixel is the sphere's front surface along that ray
    ray = np.linalg.solve(cam.pose, np.append(centre, 1))[:3]
    front = z * (1 - 0.03 / np.linalg.norm(ray))
    assert abs(int(depth[round(v), round(u)]) - front * 1000) <= 10
    assert depth[0, 0] == 0 and tuple(rgb[0, 0]) == cam.spec.background


def test_nearer_primitive_occludes_and_clip_planes_hold() -> None:
    cam = DepthCamera(CameraSpec(position=(0.0, 0.0, 0.5)))
    red, green, blue = (220, 0, 0), (0, 200, 0), (0, 0, 255)
    wall = Primitive("box", np.array([0.01, 2.0, 2.0]), _at(1.5, 0.0, 0.5), blue)
    block = Primitive("box", np.array([0.1, 0.1, 0.1]), _at(0.8, 0.0, 0.5), red)
    can = Primitive("cylinder", np.array([0.04, 0.08]), _at(1.0, 0.0, 0.5), green)  # hidden behind
    too_near = Primitive("sphere", np.array([0.02]), _at(0.25, 0.05, 0.5), red)     # inside 0.4 m
    rgb, depth = cam.render([wall, can, block, too_near])
    assert tuple(rgb[240, 320]) == red
    assert abs(int(depth[240, 320]) - 750) <= 1                  # front face of the block
    assert abs(int(depth[240, 20]) - 1495) <= 1                  # the wall's face
    assert not cv2.inRange(rgb, np.array(green), np.array(green)).any()
    u, v, _ = cam.project(np.array([0.25, 0.05, 0.5]))
    assert tuple(rgb[round(v), round(u)]) == blue and depth[round(v), round(u)] > 1400


def test_cylinder_silhouette_matches_its_size() -> None:
    cam = DepthCamera(CameraSpec(position=(0.0, 0.0, 0.5)))
    green = (0, 200, 0)
    rgb, depth = cam.render([Primitive("cylinder", np.array([0.05, 0.2]), _at(1.0, 0.0, 0.5), green)])
    mask = cv2.inRange(rgb, np.array(green), np.array(green))
    x, y, w, h = cv2.boundingRect(mask)
    assert abs(w - 2 * 525 * 0.05 / np.sqrt(1.0 - 0.05**2)) <= 2   # tangent rays
    assert abs(h - 0.2 / 0.95 * 525) <= 3
    assert abs(int(depth[240, 320]) - 950) <= 1


def test_cached_static_layer_renders_what_a_full_cast_does() -> None:
    cam = DepthCamera(CameraSpec(position=(0.0, 0.0, 0.5)))
    grey, blue, yellow = (200, 200, 200), (0, 0, 255), (255, 220, 0)
    wall = [Primitive("box", np.array([0.01, 0.19, 0.19]), _at(1.2, y, z), grey, static=True)
            for y in (-0.1, 0.1) for z in (0.4, 0.6)]
    ball = Primitive("sphere", np.array([0.05]), _at(1.0, 0.1, 0.6), yellow)

    def full_cast(prims):
        return DepthCamera(cam.spec).render([dataclasses.replace(p, static=False) for p in prims])

    for prims in ([*wall, ball],
                  [dataclasses.replace(wall[0], colour=blue), *wall[1:], ball],                 # painted
                  [*wall[:3], dataclasses.replace(wall[3], pose=_at(1.2, 0.1, 0.3)), ball]):    # moved
        rgb, depth = cam.render(prims)
        want_rgb, want_depth = full_cast(prims)
        np.testing.assert_array_equal(rgb, want_rgb)
        np.testing.assert_array_equal(depth, want_depth)
    assert (cam.render([dataclasses.replace(wall[0], colour=blue), *wall[1:]])[0] == blue).all(axis=-1).any()


def test_a_box_through_the_camera_plane_shows_its_part_beyond_the_near_plane() -> None:
    cam = DepthCamera(CameraSpec(position=(0.0, 0.0, 0.5)))
    red = (220, 0, 0)
    rod = Primitive("box", np.array([2.0, 0.05, 0.05]), _at(0.5, -0.3, 0.5), red)   # x from −0.5 to 1.5 m
    rgb, depth = cam.render([rod])
    u, v, _ = cam.project(np.array([1.0, -0.3 + 0.025, 0.5]))                      # a point on its side face
    assert tuple(rgb[round(v), round(u)]) == red
    hit = depth[(rgb == red).all(axis=-1)]
    assert hit.size > 1000 and hit.min() >= 400                                     # nothing nearer than 0.4 m
