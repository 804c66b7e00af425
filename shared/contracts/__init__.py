"""One contract per interface, the role of YARP's interface headers: each file holds an
interface's keys, words, schemas and a thin typed client, side by side, and imports neither
dartpy, OpenCV nor canopen. Modules talk to each other through these only.

- `keys`      the key table: a function for every key that exists
- `board`     control boards: modes, JointState / JointCommand, BoardClient
- `cartesian` Cartesian servers: state vocabs, frames, CartesianClient
- `sim`       the simulator: SceneState, SimClient
- `camera`    RGB-D images
- `tracker`   object features
- `rollouts`  rollout request / reply and the pool over workers
- `planner`   the planner's keys, progress, PlannerClient
- `agent`     a host's agent: its words, ProcessOutput, AgentClient
- `estop`     the emergency stop every board obeys: EStop, EStopClient
- `supervisor` the supervisor's module states, AppStatus, SupervisorClient
"""
from __future__ import annotations

import importlib

import msgspec

INTERFACES = ("board", "cartesian", "sim", "camera", "tracker", "rollouts", "planner", "agent", "estop", "supervisor")


def schemas() -> dict[str, type[msgspec.Struct]]:
    """Every schema on the wire (`name/version` → class): the bus's own and each contract's."""
    from shared.bus import codec, messages  # noqa: F401  (registers the bus's own)

    for name in INTERFACES:
        importlib.import_module(f"shared.contracts.{name}")
    return codec.registered()
