"""Rollout throughput (joint-space samples/s: B·T·substeps FK evaluations): our Rollout (DART and
DH backends, painting on) against a bare dartpy FK loop and a bare vectorized numpy DH FK (the speed
limit of a kinematic rollout), measured in the same run with the repeats interleaved so that a
busy machine slows every contender alike."""
from __future__ import annotations

import time
from typing import Callable

import numpy as np

from shared.contracts.rollouts import RolloutRequest

from shared.sim.rollout import DartKinematics, DHKinematics, Rollout
from shared.scene import load_scene
from shared.sim.world import SimWorld
from shared.robot import fk_batch, load_robot


def best_times(contenders: dict[str, Callable[[], object]], repeat: int = 7) -> dict[str, float]:
    """Best wall time of each contender over `repeat` interleaved rounds."""
    best = dict.fromkeys(contenders, np.inf)
    for _ in range(repeat):
        for name, fn in contenders.items():
            t = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t)
    return best


def main() -> None:
    robot = load_robot("teo")
    world = SimWorld(robot, load_scene("paint_wall"))
    part = robot.part("rightArm")
    snap = world.snapshot()
    skel, dofs = world.skel.clone(), world.part("rightArm").dofs
    tool = skel.getBodyNode(part.tool_link)
    dh, dk = Rollout(DHKinematics(robot)), Rollout(DartKinematics(world.skel, robot))
    B, T = 50, 20
    pts = np.random.default_rng(0).uniform(part.lower, part.upper, (B, T, 6))
    print(f"batch {B}×{T} points of the right arm holding the marker, paint wall on")
    for substeps in (1, 10):
        req = RolloutRequest(part="rightArm", joints=list(range(6)), points=pts, substeps=substeps)
        n = B * T * substeps
        q = np.random.default_rng(1).uniform(part.lower, part.upper, (n, 6))
        q_rad = np.radians(q)

        def bare_dart() -> None:
            for qi in q_rad:
                skel.setPositions(dofs, qi)
                tool.getWorldTransform().translation()

        t = best_times({"dart": bare_dart, "numpy": lambda: fk_batch(part, q),
                        "ours_dart": lambda: dk.run(req, snap), "ours_dh": lambda: dh.run(req, snap)},
                       repeat=7 if substeps == 1 else 3)
        r = {k: n / v for k, v in t.items()}
        print(f"substeps {substeps}: {n} samples")
        print(f"  bare dartpy FK loop      {r['dart']:12.0f} samples/s")
        print(f"  bare numpy DH fk_batch   {r['numpy']:12.0f} samples/s")
        print(f"  rollout, DART backend    {r['ours_dart']:12.0f} samples/s  overhead vs bare dartpy "
              f"×{r['dart'] / r['ours_dart']:.2f} (target ≤ 1.3)")
        print(f"  rollout, DH backend      {r['ours_dh']:12.0f} samples/s  ×{r['ours_dh'] / r['dart']:.1f} faster "
              f"than bare dartpy, ×{r['numpy'] / r['ours_dh']:.2f} slower than the numpy limit")


if __name__ == "__main__":
    main()
