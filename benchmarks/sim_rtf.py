"""Real-time factor of the dynamic simulation with both arms servoing, against a bare DART
World.step() loop of the same skeleton; and the camera frame rate, in the same run."""
from __future__ import annotations

import time

import numpy as np

from modules.dart_sim.camera import DepthCamera
from modules.dart_sim.scene import load_scene
from modules.dart_sim.world import SimWorld
from shared.robot import load_robot


def main() -> None:
    robot = load_robot("teo")
    scene = load_scene("paint_wall")
    world = SimWorld(robot, scene)
    for part in ("leftArm", "rightArm"):
        world.command(part, "pos", np.array([-30.0, 10.0 if part == "leftArm" else -10.0, 10, 40, 0, 0]))
    steps = 3000
    t = time.perf_counter()
    world.step(steps)
    ours = time.perf_counter() - t
    bare = SimWorld(robot, scene).world
    t = time.perf_counter()
    for _ in range(steps):
        bare.step()
    base = time.perf_counter() - t
    sim_s = steps * world.world.getTimeStep()
    print(f"our world: {sim_s / ours:6.2f}× real time; bare World.step: {sim_s / base:6.2f}× "
          f"(our overhead ×{ours / base:.2f})")
    cam = DepthCamera(scene.camera, world.camera_mount())
    prims = world.primitives()
    n = 30
    t = time.perf_counter()
    for _ in range(n):
        cam.render(prims)
    fps = n / (time.perf_counter() - t)
    print(f"camera: {fps:.1f} frames/s for {len(prims)} primitives (target ≥ 25, ratio ×{fps / 25:.2f})")


if __name__ == "__main__":
    main()
