"""The CGDA planner: its RPC key, the progress schema it publishes and a thin typed client."""
from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any

import msgspec

from shared.bus.codec import message, unit
from shared.contracts.keys import PLANNER_PROGRESS, PLANNER_RPC

if TYPE_CHECKING:
    from shared.bus.node import Node, Subscriber

RPC_KEY, PROGRESS_KEY = PLANNER_RPC, PLANNER_PROGRESS
"""The planner's keys (see the key table): one planner per experiment, so no prefix."""


@message("cgda.PlannerProgress", 1)
class PlannerProgress(msgspec.Struct, kw_only=True):
    """A job's progress: point i of N, its generation, evaluations and best fitness so far."""
    job: str
    action: str
    strategy: str
    optimizer: str
    state: str
    point: int
    points: int
    generation: int
    evaluations: int
    best_fitness: Annotated[float, unit("", "the strategy's fitness: DTW or Euclidean distance")]
    text: str = ""
    run: str = ""
    exit_code: int | None = None
    stamp: Annotated[float, unit("s")] = 0.0


class PlannerClient:
    """The planner's RPC from another process."""

    def __init__(self, node: Node, timeout: float = 10.0) -> None:
        self.node = node
        self.rpc = node.client(RPC_KEY, timeout=timeout)

    def progress(self, depth: int = 64) -> Subscriber[PlannerProgress]:
        return self.node.subscriber(PROGRESS_KEY, PlannerProgress, depth=depth, latched=False)

    def actions(self) -> list[str]:
        return list(self.rpc.call("actions"))

    def execute(self, action: str, **options: Any) -> dict[str, Any]:
        """Starts a job (options as the `execute` word takes them: strategy, optimizer, arm, joints,
        seed, points, epsilon, perform); returns its id and run folder at once."""
        words: list[Any] = ["execute", action]
        for name, value in options.items():
            words += [f"--{name}", value]
        return dict(self.rpc.call(*words))

    def learn(self, name: str, files: list[str]) -> dict[str, Any]:
        """DMF and generalization of demonstration files or folders (paths on the planner's host)."""
        return dict(self.rpc.call("learn", name, *files))

    def job(self) -> dict[str, Any]:
        return dict(self.rpc.call("job"))

    def cancel(self) -> Any:
        return self.rpc.call("cancel")
