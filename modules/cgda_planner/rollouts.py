"""The planner's fitness evaluator: one optimizer batch → one batch of simulator rollouts.

`SimRollouts` is the `evaluate(joint_trajectories[B, P, J]) -> features[B, P, F]` that
`shared.cgda.execution.Execution` expects. Each call is one rollout request spread over every live
simulator process (a `RolloutPool`), on this host or any other on the same Zenoh network, so
adding a worker adds throughput. Every trajectory starts from the same `start` pose, so rollouts
do not depend on where the live arm happens to be, and a resumed run sees the same world.
"""
from __future__ import annotations

import hashlib
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from shared.contracts.rollouts import ROLLOUT_TIMEOUT, RolloutPool, RolloutRequest
from shared.bus import Node

from .features import FeatureMap


@dataclass
class SimRollouts:
    """Joint trajectories of `joints` of `part` (deg) → the action's features, by the simulators."""
    node: Node
    part: str
    joints: Sequence[int]
    start: np.ndarray
    features: FeatureMap
    prefix: str = "teoSim"
    substeps: int = 10
    timeout: float = ROLLOUT_TIMEOUT
    rollouts: int = 0
    seconds: float = 0.0
    workers: set[str] = field(default_factory=set)
    last_orders: list[list[int]] = field(default_factory=list)   # squares painted, per trajectory of the last call
    distinct: set[bytes] = field(default_factory=set)            # digests of every trajectory rolled out

    def __post_init__(self) -> None:
        self._pool = RolloutPool(self.node, self.prefix, self.timeout)

    def __call__(self, trajectories: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        request = RolloutRequest(part=self.part, joints=list(self.joints),
                                 points=np.ascontiguousarray(trajectories, dtype=float),
                                 start=np.asarray(self.start, float), substeps=self.substeps)
        reply = self._pool.run(request)
        self.rollouts += len(trajectories)
        self.distinct.update(hashlib.blake2b(q.tobytes(), digest_size=16).digest() for q in request.points)
        self.seconds += time.perf_counter() - t0
        self.workers.update(reply.workers)
        self.last_orders = reply.order
        return self.features.from_rollout(reply)
