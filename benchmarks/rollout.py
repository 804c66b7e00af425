"""Rollout throughput (trajectory points/s): our Rollout (DH and DART backends) against a bare
dartpy FK loop and a bare vectorized numpy DH FK (the speed limit), measured in the same run."""
from __future__ import annotations

import time

import numpy as np

from modules.dart_sim.rollout import DartKinematics, DHKinematics, Rollout, RolloutRequest
from modules.dart_sim.scene import load_scene
from modules.dart_sim.world import SimWorld
from shared.robot import fk_batch, load_robot


def rate(fn, points: int, repeat: int = 3) -> float:
    best = min(_timed(fn) for _ in range(repeat))
    return points / best


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def main() -> None:
    robot = load_robot("teo")
    world = SimWorld(robot, load_scene("paint_wall"))
    part = robot.part("rightArm")
    B, T = 50, 20
    pts = np.random.default_rng(0).uniform(part.lower, part.upper, (B, T, 6))
    req = RolloutRequest(part="rightArm", joints=list(range(6)), points=pts, substeps=1)
    snap = world.snapshot()
    q = pts.reshape(-1, 6)
    skel, d = world.skel.clone(), world.part("rightArm")
    tool = skel.getBodyNode(part.tool_link)

    def bare_dart() -> None:
        for qi in np.radians(q):
            skel.setPositions(d.dofs, qi)
            tool.getWorldTransform().translation()

    n = B * T
    r_dart = rate(bare_dart, n)
    r_numpy = rate(lambda: fk_batch(part, q), n)
    dh, dk = Rollout(DHKinematics(robot)), Rollout(DartKinematics(world.skel, robot))
    r_ours_dh = rate(lambda: dh.run(req, snap), n)
    r_ours_dart = rate(lambda: dk.run(req, snap), n)
    print(f"batch {B}×{T} points, paint wall on, substeps 1")
    print(f"bare dartpy FK loop      {r_dart:12.0f} points/s")
    print(f"bare numpy DH fk_batch   {r_numpy:12.0f} points/s")
    print(f"rollout, DART backend    {r_ours_dart:12.0f} points/s  overhead vs bare dartpy ×{r_dart / r_ours_dart:.2f}")
    print(f"rollout, DH backend      {r_ours_dh:12.0f} points/s  vs bare dartpy ×{r_ours_dh / r_dart:.1f} faster, "
          f"vs numpy limit ×{r_numpy / r_ours_dh:.2f} slower")


if __name__ == "__main__":
    main()
