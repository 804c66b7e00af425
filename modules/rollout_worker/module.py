"""A rollout worker: the scene's world, never stepped, answering rollouts on
`<prefix>/rollout/<name>` for the planner's pool. Run as many as there are cores to spare, on this
host or another (`--connect`); the pool finds them by their `@meta`, balances over them, and
watches their `@alive` tokens, so a worker that dies mid-batch has its chunk rolled out by another.
"""
from __future__ import annotations

import argparse
from typing import Any

from shared.contracts import keys
from shared.contracts.rollouts import ROLLOUT_TIMEOUT, RolloutReply, RolloutRequest
from shared.module import Module
from shared.robot import load_robot
from shared.scene import load_scene
from shared.sim.rollout import Rollout, choose_kinematics
from shared.sim.world import SimWorld


class RolloutWorker(Module):
    """Kinematic rollouts on a snapshot of the scene as it starts: no clock, camera or hardware keys."""
    name = "rollout_worker"
    period = 1.0

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--scene", default="paint_wall", help="scene name in apps/scenes or a path")

    def configure(self, args: argparse.Namespace) -> None:
        scene = load_scene(args.scene)
        world = SimWorld(load_robot(scene.robot), scene)
        self.snapshot = world.snapshot()
        self.rollout = Rollout(choose_kinematics(world.skel, world.robot))
        self.rollouts = 0
        self.node.serve_typed(keys.rollout_worker(self.prefix, args.name), RolloutRequest, self._rollout,
                              timeout=ROLLOUT_TIMEOUT)

    def _rollout(self, request: RolloutRequest) -> RolloutReply:
        reply = self.rollout.run(request, self.snapshot)
        reply.workers = [self.args.name]
        self.rollouts += len(request.points)
        return reply

    def status(self) -> dict[str, Any]:
        return {"trajectories": self.rollouts}
