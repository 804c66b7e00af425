"""Real-time factor of the dynamic simulation with both arms servoing, against a bare DART
World.step() loop of the same skeleton (its servo actuators holding still); and the camera frame rate with the right arm in view,
with the static layer cached against casting every primitive each frame, in the same run."""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from shared.sim.camera import DepthCamera
from shared.scene import load_scene
from shared.sim.world import SimWorld
from shared.robot import ik, load_robot


def frames_per_second(camera: DepthCamera, prims: list, n: int = 30) -> float:
    camera.render(prims)                                   # the first frame casts the static layer
    t = time.perf_counter()
    for _ in range(n):
        camera.render(prims)
    return n / (time.perf_counter() - t)


def main() -> None:
    robot = load_robot("teo")
    scene = load_scene("paint_wall")
    world = SimWorld(robot, scene)
    for part in ("leftArm", "rightArm"):
        world.command(part, "pos", np.array([-30.0, 10.0 if part == "leftArm" else -10.0, 10, 40, 0, 0]))
    # baseline: the same world with DART's servo actuators holding still and no Python in the loop
    bare = SimWorld(robot, scene).world
    chunk, rounds = 500, 6
    ours = base = 0.0
    for _ in range(rounds):                                # interleaved, so load hits both alike
        t = time.perf_counter()
        world.step(chunk)
        ours += time.perf_counter() - t
        t = time.perf_counter()
        for _ in range(chunk):
            bare.step(False)
        base += time.perf_counter() - t
    sim_s = rounds * chunk * world.world.getTimeStep()
    print(f"dynamics, both arms servoing: our world {sim_s / ours:6.2f}× real time; bare World.step "
          f"{sim_s / base:6.2f}× (our overhead ×{ours / base:.2f})")

    arm = robot.part("rightArm")
    reach = np.eye(4)
    reach[:3, 3] = (0.55, -0.15, 0.6)                      # in front of the head camera
    q = ik(arm, reach, orientation_weight=0.0).q_deg
    world.skel.setPositions(world.part("rightArm").dofs, np.radians(q))
    cam = DepthCamera(scene.camera, world.camera_mount())
    prims = world.primitives()
    cached = frames_per_second(cam, prims)
    full = frames_per_second(DepthCamera(scene.camera, world.camera_mount()),
                             [dataclasses.replace(p, static=False) for p in prims])
    t = time.perf_counter()
    for _ in range(30):
        world.primitives()
    pose_ms = (time.perf_counter() - t) / 30 * 1e3
    print(f"camera, {len(prims)} primitives, right arm in view: {cached:.0f} frames/s with the static "
          f"layer cached, {full:.0f} frames/s casting all (×{cached / full:.1f}); target 25 (×{cached / 25:.1f}); "
          f"collecting the primitives {pose_ms:.2f} ms/frame")


if __name__ == "__main__":
    main()
