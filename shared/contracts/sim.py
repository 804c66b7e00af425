"""The simulator's control interface: scene state (`<prefix>/scene/state`, and the `scene` reply of
`<prefix>/sim/rpc`, the same fields) and a thin typed client of `<prefix>/sim/rpc`."""
from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Sequence

import msgspec
import numpy as np

from shared.bus.codec import message, plain, unit

if TYPE_CHECKING:
    from shared.bus.node import Node


@message("cgda.SceneState", 1)
class SceneState(msgspec.Struct, kw_only=True):
    """Paint wall state (squares in painting order, %) and where every object is."""
    squares: int
    order: list[int]
    percent: Annotated[float, unit("%")]
    objects: list[str]
    positions: Annotated[np.ndarray, unit("m", "(objects, 3), root frame")]
    held: dict[str, str]                    # object → the part holding it
    time: Annotated[float, unit("s", "simulated time")]
    stamp: Annotated[float, unit("s")]

    def position(self, obj: str) -> np.ndarray:
        """(3,) m; raises KeyError naming the objects there are."""
        if obj not in self.objects:
            raise KeyError(f"no object {obj!r} in the scene; there are {self.objects}")
        return np.asarray(self.positions[self.objects.index(obj)], float)

    def words(self) -> dict[str, Any]:
        """The RPC reply: the same fields as plain msgpack values."""
        return plain(msgspec.structs.asdict(self))


def _arrays(typ: type, obj: Any) -> Any:
    if typ is np.ndarray:
        return np.asarray(obj, float)
    raise NotImplementedError(typ)


class SimClient:
    """The simulator's RPC (`keys.sim_rpc(prefix)`) from another process."""

    def __init__(self, node: Node, key: str, timeout: float = 5.0) -> None:
        self.rpc = node.client(key, timeout=timeout)

    def reset(self) -> None:
        self.rpc.call("reset")

    def scene(self) -> SceneState:
        return msgspec.convert(self.rpc.call("scene"), SceneState, dec_hook=_arrays)

    def set_pose(self, obj: str, xyz: Sequence[float], rpy: Sequence[float] = ()) -> None:
        """Moves `obj` to `xyz` (m), turned to `rpy` (deg, fixed axes) or keeping its orientation."""
        self.rpc.call("set", "pose", obj, *map(float, xyz), *map(float, rpy))

    def pose(self, obj: str) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and roll pitch yaw (deg)."""
        p = np.asarray(self.rpc.call("get", "pose", obj), float)
        return p[:3], p[3:]

