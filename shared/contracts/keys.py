"""The key table: every key the system uses, built in one place (YARP's `/teo/leftArm/state:o` is
our `teo/leftArm/state`).

`<prefix>` plays the part of `YARP_PORT_PREFIX` (`teo` on the robot, `teoSim` in simulation), so
the same client works on either by changing one word. Modules build their keys with these
functions only; `TABLE` lists them for the README and `cgda schema`, and a test checks that the
README's table says the same.
"""
from __future__ import annotations

from dataclasses import dataclass

from shared.bus.keys import alive_key, join, meta_key, validate_chunk

__all__ = ["KeySpec", "TABLE", "alive_key", "meta_key", "module_rpc", "part_state", "part_command", "part_rpc",
           "part_trajectory", "cartesian_rpc", "estop", "estop_state", "can_bus", "part_speed", "hw_state", "hw_setpoint",
           "sim_rpc", "scene_state",
           "camera", "rollout", "rollout_worker", "tracker_features", "tracker_debug", "PLANNER_RPC", "PLANNER_PROGRESS", "agent_rpc",
           "agent_events"]


# -- a module's own -------------------------------------------------------------------------------
def module_rpc(name: str) -> str:
    """`<name>/rpc`: every module's vocabulary (`help`, `status`, `quit`, and its own words)."""
    return join(name, "rpc")


# -- control boards (controller_manager) ----------------------------------------------------------
def part_state(prefix: str, part: str) -> str:
    return join(prefix, part, "state")


def part_command(prefix: str, part: str) -> str:
    return join(prefix, part, "command")


def part_rpc(prefix: str, part: str) -> str:
    return join(prefix, part, "rpc")


def part_trajectory(prefix: str, part: str) -> str:
    return join(prefix, part, "trajectory")


def cartesian_rpc(prefix: str, part: str) -> str:
    return join(prefix, part, "CartesianControl", "rpc")


def estop(prefix: str) -> str:
    """`<prefix>/estop`: emergency stop announcements, obeyed by every board under the prefix."""
    return join(prefix, "estop")


def estop_state(prefix: str, part: str) -> str:
    """`<prefix>/estop/<part>`: the estop state one board obeys; `part` may be `*` (every board)."""
    return join(prefix, "estop", part)


def can_bus(prefix: str, channel: str) -> str:
    """`<prefix>/can/<channel>`: the frames of one CAN bus carried over Zenoh (python-can's `zenoh` interface)."""
    return join(prefix, "can", channel)


def part_speed(prefix: str, part: str) -> str:
    """The example module's derived key (modules/joint_monitor)."""
    return join(prefix, part, "speed")


# -- hardware (the simulator, or the drives under the controller manager) -------------------------
def hw_state(prefix: str, part: str) -> str:
    return join(prefix, "hw", part, "state")


def hw_setpoint(prefix: str, part: str) -> str:
    """`part` may be `*`: the simulator takes every part's setpoints on one subscriber."""
    return join(prefix, "hw", part, "setpoint")


# -- simulator ------------------------------------------------------------------------------------
def sim_rpc(prefix: str) -> str:
    return join(prefix, "sim", "rpc")


def scene_state(prefix: str) -> str:
    return join(prefix, "scene", "state")


def camera(prefix: str, stream: str) -> str:
    """`<prefix>/xtion/rgb` or `<prefix>/xtion/depth`: the head's RGB-D camera."""
    if stream not in ("rgb", "depth"):
        raise ValueError(f"camera stream is rgb or depth, not {stream!r}")
    return join(prefix, "xtion", stream)


# -- rollouts -------------------------------------------------------------------------------------
def rollout(prefix: str) -> str:
    """The live simulator's rollouts (any one simulator)."""
    return join(prefix, "rollout")


def rollout_worker(prefix: str, worker: str) -> str:
    """One worker's rollouts; the pool finds workers by this key in their `@meta`."""
    return join(prefix, "rollout", worker)


# -- tracker --------------------------------------------------------------------------------------
def tracker_features(obj: str) -> str:
    """`obj` may be `*`: every tracked object."""
    return join("tracker", obj, "features")


def tracker_debug() -> str:
    return join("tracker", "debug")


# -- planner -----------------------------------------------------------------------------------
PLANNER_RPC = "cgda/planner/rpc"
PLANNER_PROGRESS = "cgda/planner/progress"


# -- host agents (the supervisor's processes on other hosts) --------------------------------------
def agent_rpc(host: str) -> str:
    """`agent/<host>/rpc`: the words of the agent that starts processes on `host`."""
    return join("agent", validate_chunk(host, "host name"), "rpc")


def agent_events(host: str) -> str:
    """`agent/<host>/events`: output lines and exits of the processes that agent started."""
    return join("agent", validate_chunk(host, "host name"), "events")


@dataclass(frozen=True)
class KeySpec:
    """One row of the key table: the key's pattern, how it is used, what it carries, who serves it."""
    pattern: str
    kind: str               # pub | sub | queryable | liveliness
    schema: str             # the message (or request → reply) it carries
    served_by: str
    what: str


TABLE: tuple[KeySpec, ...] = (
    KeySpec("<prefix>/<part>/state", "pub, 100 Hz", "cgda.JointState", "controller_manager",
            "joint positions (deg), velocities, torques, modes"),
    KeySpec("<prefix>/<part>/command", "sub", "cgda.JointCommand", "controller_manager",
            "streamed references (mode + values); a watchdog holds position when it stops"),
    KeySpec("<prefix>/<part>/rpc", "queryable", "cgda.RpcRequest → cgda.RpcReply", "controller_manager",
            "joint vocabulary: get encs, set pos J V, set icmd cmod J MODE, …"),
    KeySpec("<prefix>/<part>/trajectory", "queryable", "cgda.JointTrajectory → cgda.TrajectoryResult",
            "controller_manager", "a whole timed joint trajectory run in the board's loop; answered when it ends"),
    KeySpec("<prefix>/<part>/CartesianControl/rpc", "queryable", "cgda.RpcRequest → cgda.RpcReply",
            "controller_manager", "Cartesian vocabulary: stat, inv, movj, relj, movl, movv, stop, wait, …"),
    KeySpec("<prefix>/estop", "sub", "cgda.EStop", "controller_manager",
            "emergency stop: engaged (reason, source) or reset; every board holds and refuses commands until reset"),
    KeySpec("<prefix>/estop/<part>", "queryable", "cgda.EStopQuery → cgda.EStop", "controller_manager",
            "the estop state a board obeys: a starting board adopts the newest, so the estop stays latched"),
    KeySpec("<prefix>/can/<channel>", "pub / sub", "CAN frames (shared/can/zenoh_bus.py)", "can_drives, controller_manager",
            "one CAN bus between emulated drives and the CAN back end, across processes and hosts"),
    KeySpec("<prefix>/hw/<part>/state", "pub", "cgda.JointState", "dart_sim",
            "the hardware's joint state (what a drive reports)"),
    KeySpec("<prefix>/hw/<part>/setpoint", "sub", "cgda.JointCommand", "dart_sim",
            "the hardware's setpoints: pos (servo), vel, torq"),
    KeySpec("<prefix>/sim/rpc", "queryable", "cgda.RpcRequest → cgda.RpcReply", "dart_sim",
            "simulator control: reset, pause, run, step, set/get pose, attach, detach, scene, camera"),
    KeySpec("<prefix>/scene/state", "pub, 10 Hz", "cgda.SceneState", "dart_sim",
            "painted squares in order, % painted, object positions, what each hand holds"),
    KeySpec("<prefix>/xtion/rgb", "pub, 30 Hz", "cgda.Image", "dart_sim", "colour frames (rgb8)"),
    KeySpec("<prefix>/xtion/depth", "pub, 30 Hz", "cgda.Image", "dart_sim", "depth frames (mono16, mm)"),
    KeySpec("<prefix>/rollout", "queryable", "cgda.RolloutRequest → cgda.RolloutReply", "dart_sim",
            "a batch of joint trajectories → feature trajectories, on the live world's snapshot"),
    KeySpec("<prefix>/rollout/<worker>", "queryable", "cgda.RolloutRequest → cgda.RolloutReply",
            "dart_sim, rollout_worker", "the same, one worker; the planner's pool spreads batches over them"),
    KeySpec("tracker/<object>/features", "pub", "cgda.Features", "camera_tracker",
            "named object features (mm, %, deg, HSV)"),
    KeySpec("tracker/debug", "pub", "cgda.Image", "camera_tracker", "the segmentation drawn on the frame"),
    KeySpec("cgda/planner/rpc", "queryable", "cgda.RpcRequest → cgda.RpcReply", "cgda_planner",
            "learn, recognize, execute, job, cancel, actions"),
    KeySpec("cgda/planner/progress", "pub", "cgda.PlannerProgress", "cgda_planner",
            "a job's point, generation, evaluations, best fitness"),
    KeySpec("<prefix>/<part>/speed", "pub, 100 Hz", "cgda.JointSpeed", "joint_monitor (the example module)",
            "each joint's |velocity| (deg/s) and the highest since the start"),
    KeySpec("agent/<host>/rpc", "queryable", "cgda.RpcRequest → cgda.RpcReply", "cgda agent",
            "start, stop, list processes on that host and read their logs: spawn, stop, ps, logs"),
    KeySpec("agent/<host>/events", "pub", "cgda.ProcessOutput", "cgda agent",
            "output lines and exits of the processes the host's agent started, in order"),
    KeySpec("<name>/rpc", "queryable", "cgda.RpcRequest → cgda.RpcReply", "every module",
            "help, status, quit and the module's own words (supervisor/rpc: ps, restart, stop, …)"),
    KeySpec("@alive/<name>", "liveliness", "—", "every module", "presence, for cgda ls and readiness"),
    KeySpec("@meta/<name>", "queryable", "msgpack map", "every module",
            "name, pid, host, started, keys with their schemas"),
)
