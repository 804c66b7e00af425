"""Time from a controller manager's SIGKILL to the standstill of a drive it was moving in velocity
mode: the drives' heartbeat consumer (CiA 301 0x1016) at work.

The emulated drives (`python -m modules.can_drives`, left arm, CAN over Zenoh) run for the whole
benchmark; each round starts a controller manager on them, recovers the joints it finds faulted
(`fidl`: the previous round's kill left them in FAULT), starts a velocity move of joint 0 at
10 deg/s, SIGKILLs the controller manager and polls the drive over the drives' RPC until its
motor stands. The figure to expect is the consumer time the controller configures (CanBackend's
`consumer_timeout`, printed beside) plus the drive's 10 ms loop and the poll period; without the
consumer the drive keeps its last velocity until it hits its software limit.

    .venv/bin/python benchmarks/heartbeat_consumer.py [--rounds 5]
"""
from __future__ import annotations

import argparse
import inspect
import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from modules.controller_manager.backends.can import CanBackend       # noqa: E402
from shared.bus import BusSettings, Node, free_endpoint              # noqa: E402

POLL = 0.01
CONTROLLER = ["-m", "modules.controller_manager", "--backend", "can", "--interface", "zenoh",
              "--channel", "leftArm=leftArm", "--parts", "leftArm"]


def wait_for(predicate, timeout: float, step: float = 0.05) -> bool:  # noqa: ANN001
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return False


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    endpoint, namespace = free_endpoint(), f"bench-{uuid.uuid4().hex[:8]}"
    router = Node("router", BusSettings(mode="router", listen=(endpoint,), connect=(), namespace=namespace),
                  presence=False)
    settings = BusSettings(connect=(endpoint,), namespace=namespace)
    env = {**os.environ, **settings.to_env(), "PYTHONPATH": str(ROOT)}
    client = Node("bench", settings)
    procs: list[subprocess.Popen[bytes]] = []

    def spawn(argv: list[str], name: str) -> subprocess.Popen[bytes]:
        proc = subprocess.Popen([sys.executable, *argv], env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        procs.append(proc)
        if not router.watch_presence().wait(lambda alive: name in alive, 60.0):
            raise SystemExit(f"{name} did not start")
        return proc

    times: list[float] = []
    try:
        spawn(["-m", "modules.can_drives", "--parts", "leftArm"], "can_drives")
        drives = client.client("can_drives/rpc", timeout=10.0)
        for n in range(args.rounds):
            controller = spawn(CONTROLLER, "controller_manager")
            arm = client.client("teoSim/leftArm/rpc", timeout=10.0)
            for j in sorted(int(k) for k in arm.call("get", "faults")):
                arm.call("set", "icmd", "cmod", j, "fidl")
            arm.call("set", "icmd", "cmod", 0, "vel")
            arm.call("set", "vmo", 0, 10.0 if n % 2 == 0 else -10.0)          # stays within the limits
            if not wait_for(lambda: abs(drives.call("get", "drive", 21)["velocity"]) > 9.0, 10.0):
                raise SystemExit("the velocity move did not start")
            killed = time.monotonic()
            controller.kill()
            while drives.call("get", "drive", 21)["velocity"] != 0.0:
                if time.monotonic() - killed > 10.0:
                    raise SystemExit("the drive did not stop within 10 s")
                time.sleep(POLL)
            times.append(time.monotonic() - killed)
            controller.wait(10)
            router.watch_presence().wait(lambda alive: "controller_manager" not in alive, 10.0)
            print(f"round {n + 1}: SIGKILL → standstill {times[-1]:.3f} s", flush=True)
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(5)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        client.close()
        router.close()
    consumer = inspect.signature(CanBackend.__init__).parameters["consumer_timeout"].default
    t = np.array(times)
    print(f"SIGKILL → standstill over {len(t)} rounds: median {np.median(t):.3f} s, range "
          f"{t.min():.3f}–{t.max():.3f} s (consumer time {consumer:g} s, drive loop 0.01 s, poll {POLL:g} s)")


if __name__ == "__main__":
    main()
