"""What the planner can ask the simulator to measure, and how a rollout becomes features.

An action's features are matched by name with what a rollout (or the live scene) reports:

| feature | unit | meaning |
|---|---|---|
| `X` `Y` `Z` | mm | the tracked object's centroid (the object the arm holds), robot root frame |
| `painted` | % | share of the wall's squares painted |
| `painted_Y` `painted_Z` | mm | centroid of the painted squares (the wall's centre while none is) |

% painted alone says how much is painted, not where; the centroid of the painted region (what a
colour tracker reports for the painted colour) pins down which square was added at each point.
So the goal of a wall action follows its features (`WallGoal`): with `painted` only (the thesis's
feature, 7.3.2) it is the *number* of squares the demonstrations paint, the thesis's criterion;
with `painted` and the centroid (ours) it is those squares *in the demonstrated order*. The
camera tracker publishes `X Y Z` too; older recordings' lower-case `x y z` are accepted.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from shared.contracts.rollouts import RolloutReply
from shared.scene import PaintWall, WallSpec

SPATIAL = ("X", "Y", "Z")
WALL = ("painted", "painted_Y", "painted_Z")
KNOWN = SPATIAL + WALL


def canonical(name: str) -> str:
    """The planner's name for a feature: older recordings' lower-case `x y z` are `X Y Z`."""
    return name.upper() if name in ("x", "y", "z") else name


class FeatureError(ValueError):
    """An action asks for a feature the simulator cannot measure."""


@dataclass(frozen=True)
class WallGoal:
    """What a wall action must paint: `count` squares, and in `order` when `ordered` (the features
    carry the centroid). An ordered goal whose order is None (the generalized trajectory adds several
    squares between two points) is met by no trajectory, and says so."""
    count: int
    ordered: bool
    order: list[int] | None = None

    def met(self, painted: Sequence[int]) -> bool:
        """`painted`: the squares painted, in order, by a trajectory."""
        if self.ordered:
            return self.order is not None and list(painted) == self.order
        return len(painted) == self.count

    @property
    def criterion(self) -> str:
        if not self.ordered:
            return f"{self.count} squares painted, as many as demonstrated (% painted alone says how many, not which)"
        if self.order is None:
            return (f"the {self.count} demonstrated squares in the demonstrated order, which the generalized "
                    f"trajectory does not define (several squares added between two points)")
        return f"the {self.count} demonstrated squares painted, in the demonstrated order"


class FeatureMap:
    """Builds `[…, F]` feature arrays in the order of an action's `names`."""

    def __init__(self, names: Sequence[str], wall: WallSpec | None = None) -> None:
        self.names = tuple(names)
        self.keys = tuple(canonical(n) for n in self.names)
        unknown = [n for n, k in zip(self.names, self.keys) if k not in KNOWN]
        if unknown:
            raise FeatureError(f"features {unknown} cannot be measured in simulation; known: {list(KNOWN)}")
        if not self.names:
            raise FeatureError("an action needs at least one feature")
        self.wall = PaintWall(wall) if wall is not None else None
        if self.wall is None and set(self.keys) & set(WALL):
            raise FeatureError(f"features {sorted(set(self.keys) & set(WALL))} need a scene with a paint wall")
        if set(self.keys) & set(WALL) and "painted" not in self.keys:
            raise FeatureError(f"features {self.names}: the painted region's centroid needs `painted` (% of the "
                               f"wall) beside it, or a wall action has no goal")

    @property
    def spatial(self) -> bool:
        """True when every feature is a position (success is then a distance per point)."""
        return set(self.keys) <= set(SPATIAL)

    @property
    def squares(self) -> int:
        return len(self.wall.centres) if self.wall else 0

    def painted_centroid(self, order: Sequence[int]) -> np.ndarray:
        """(Y, Z) in mm of the squares in `order`; the wall's centre when empty."""
        assert self.wall is not None
        centres = self.wall.centres[list(order)] if len(order) else self.wall.centres
        return 1000.0 * centres[:, 1:].mean(axis=0)

    def row(self, xyz_mm: np.ndarray, percent: float, order: Sequence[int]) -> np.ndarray:
        """The features of one instant: object position (mm), % painted, squares painted so far."""
        values = {"X": xyz_mm[0], "Y": xyz_mm[1], "Z": xyz_mm[2], "painted": percent}
        if self.wall is not None:
            values["painted_Y"], values["painted_Z"] = self.painted_centroid(order)
        return np.array([values[k] for k in self.keys], dtype=float)

    def from_rollout(self, reply: RolloutReply) -> np.ndarray:
        """`[B, T, F]` from a rollout reply (positions, % after each point, order painted)."""
        columns = {"X": reply.xyz[..., 0], "Y": reply.xyz[..., 1], "Z": reply.xyz[..., 2],
                   "painted": reply.painted}
        if self.wall is not None and {"painted_Y", "painted_Z"} & set(self.keys):
            centroid = self._running_centroids(reply)
            columns["painted_Y"], columns["painted_Z"] = centroid[..., 0], centroid[..., 1]
        return np.stack([columns[k] for k in self.keys], axis=-1).astype(float)

    def _running_centroids(self, reply: RolloutReply) -> np.ndarray:
        """`[B, T, 2]`: the centroid of the squares painted by each instant, for the whole batch at
        once (this runs in the planner on every batch while the workers wait)."""
        n = self.squares
        counts = np.rint(reply.painted / 100.0 * n).astype(int)                  # [B, T]
        lengths = np.array([len(o) for o in reply.order], dtype=int)               # [B]
        order = np.zeros((len(reply.order), n), dtype=int)
        order[np.arange(n) < lengths[:, None]] = [s for o in reply.order for s in o]
        # running[b, k]: the centroid of trajectory b's first k squares (the wall's centre for k = 0)
        sums = np.cumsum(1000.0 * self.wall.centres[order, 1:], axis=1)            # [B, n, 2]
        running = np.concatenate([np.broadcast_to(self.painted_centroid([]), (len(order), 1, 2)),
                                  sums / np.arange(1, n + 1)[None, :, None]], axis=1)
        k = np.minimum(counts, lengths[:, None])
        return np.take_along_axis(running, k[..., None], axis=1)

    def goal(self, generalized: np.ndarray) -> WallGoal | None:
        """The wall action's goal from its generalized trajectory (None for an action without a wall):
        the squares its final % paints (% × squares / 100), in its order when it carries the centroid."""
        if "painted" not in self.keys:                # the constructor refused % without a wall
            return None
        count = int(np.rint(generalized[-1, self.keys.index("painted")] / 100.0 * self.squares))
        if not set(WALL) <= set(self.keys):
            return WallGoal(count, ordered=False)
        order = self.order_of(generalized)
        return WallGoal(count if order is None else len(order), ordered=True, order=order)

    def order_of(self, generalized: np.ndarray) -> list[int] | None:
        """The squares a generalized PAINT trajectory adds, in order, when it carries % and centroid.

        Between two points with n and n + 1 squares, the new square's centre is
        (n + 1)·c' − n·c; it is matched to the nearest centre. None when the trajectory does not say.
        """
        if self.wall is None or not set(WALL) <= set(self.keys):
            return None
        idx = [self.keys.index(n) for n in WALL]
        pct, yz = generalized[:, idx[0]], generalized[:, idx[1:]] / 1000.0
        counts = np.rint(pct / 100.0 * self.squares).astype(int)
        order: list[int] = []
        prev_n, prev_c = 0, np.zeros(2)
        for n, c in zip(counts, yz):
            if n == prev_n + 1:
                new = n * c - prev_n * prev_c
                free = [i for i in range(self.squares) if i not in order]
                order.append(min(free, key=lambda i: float(np.linalg.norm(self.wall.centres[i, 1:] - new))))
            elif n != prev_n:
                return None                          # several squares at once: the order is not defined
            prev_n, prev_c = n, c
        return order
