"""Control-board timing on the sim back end, each figure beside the raw bus round trip of the same run.

Starts a router, the dart_sim module and the controller manager (leftArm, sim back end) as
processes, then measures from this process:
- the period of `teoSim/leftArm/state` (nominal 10 ms): p50, p99 and the jitter |period − 10 ms|;
- console command → hardware setpoint: `set vmo 0 ±1` over word RPC until the matching
  `teoSim/hw/leftArm/setpoint` sample arrives here (p50, p99);
- the baseline: raw Zenoh pub/sub ping-pong round trip between two plain sessions on the same
  router, with the same loopback and machine load.
Prints the figures and their ratios to the raw round trip.

    .venv/bin/python benchmarks/control_jitter.py [--seconds 5] [--commands 200]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import threading
import time
import uuid
from dataclasses import replace
from pathlib import Path

import numpy as np
import psutil
import zenoh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from modules.supervisor.process import end_processes  # noqa: E402
from shared.bus import BusSettings, Node, free_endpoint  # noqa: E402
from shared.contracts.board import JointCommand, JointState  # noqa: E402



def percentiles(x: list[float] | np.ndarray) -> tuple[float, float]:
    a = np.asarray(x) * 1000.0
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def raw_round_trip(settings: BusSettings, rounds: int) -> list[float]:
    """Plain zenoh-python ping-pong between two sessions through the router (seconds)."""
    ping, pong = zenoh.open(settings.zenoh_config()), zenoh.open(settings.zenoh_config())
    try:
        echo = pong.declare_publisher("bench/pong", express=True)
        pong.declare_subscriber("bench/ping", lambda s: echo.put(s.payload))
        got = threading.Event()
        ping.declare_subscriber("bench/pong", lambda s: got.set())
        out = ping.declare_publisher("bench/ping", express=True)
        while not out.matching_status.matching:
            time.sleep(0.01)
        time.sleep(0.2)
        rtts = []
        for i in range(rounds + 50):
            got.clear()
            t0 = time.perf_counter()
            out.put(b"x" * 256)
            if not got.wait(1.0):
                continue
            if i >= 50:
                rtts.append(time.perf_counter() - t0)
        return rtts
    finally:
        ping.close()
        pong.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="state stream sampling time")
    parser.add_argument("--commands", type=int, default=200, help="console commands timed")
    args = parser.parse_args()

    endpoint = free_endpoint()
    base = BusSettings(connect=(endpoint,), namespace=f"bench-{uuid.uuid4().hex[:8]}")
    router = Node("bench_router", replace(base, mode="router", listen=(endpoint,), connect=()), presence=False)
    env = {**__import__("os").environ, **base.to_env(), "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen([sys.executable, "-m", "modules.dart_sim", "--no-camera"], env=env, cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    node = Node("bench_client", base)
    try:
        presence = router.watch_presence()
        if not presence.wait(lambda alive: "dart_sim" in alive, 60):
            raise SystemExit("dart_sim did not start")
        procs.append(subprocess.Popen([sys.executable, "-m", "modules.controller_manager", "--parts", "leftArm",
                                       "--no-cartesian"], env=env, cwd=ROOT,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        if not presence.wait(lambda alive: "controller_manager" in alive, 60):
            raise SystemExit("controller_manager did not start")

        arrivals: list[float] = []
        node.subscriber("teoSim/leftArm/state", JointState, depth=1,
                        on_message=lambda _m: arrivals.append(time.perf_counter()))
        time.sleep(0.5)
        arrivals.clear()
        time.sleep(args.seconds)
        samples = list(arrivals)              # the subscriber keeps appending
        periods = np.diff(np.array(samples))
        jitter = np.abs(periods - 0.01)

        seen: dict[float, float] = {}
        node.subscriber("teoSim/hw/leftArm/setpoint", JointCommand, depth=1, latched=False,
                        on_message=lambda c: c.mode == "vel" and seen.setdefault(float(c.values[0]), time.perf_counter()))
        rpc = node.client("teoSim/leftArm/rpc", timeout=5.0)
        rpc.call("set", "icmd", "cmod", 0, "vel")
        latencies = []
        for i in range(args.commands):
            value = round((1.0 if i % 2 else -1.0) * (1.0 + i * 1e-3), 6)
            seen.pop(value, None)
            t0 = time.perf_counter()
            rpc.call("set", "vmo", 0, value)
            deadline = time.monotonic() + 1.0
            while value not in seen and time.monotonic() < deadline:
                time.sleep(0.0002)
            if value in seen:
                latencies.append(seen[value] - t0)
        rpc.call("set", "vmo", 0, 0.0)
        rpc.call("set", "icmd", "cmod", 0, "pos")

        rtt = raw_round_trip(base, 500)
    finally:
        node.close()
        end_processes([psutil.Process(p.pid) for p in procs], timeout=5)
        for p in procs:
            p.wait()
        router.close()

    rtt50, rtt99 = percentiles(rtt)
    per50, per99 = percentiles(periods)
    jit50, jit99 = percentiles(jitter)
    lat50, lat99 = percentiles(latencies)
    print(f"state stream: {len(samples)} samples in {args.seconds:g} s "
          f"({len(samples) / args.seconds:.1f} Hz, nominal 100 Hz)")
    print(f"  period   p50 {per50:7.3f} ms   p99 {per99:7.3f} ms")
    print(f"  jitter   p50 {jit50:7.3f} ms   p99 {jit99:7.3f} ms   (|period − 10 ms|)")
    print(f"command → hw setpoint ({len(latencies)}/{args.commands} seen):")
    print(f"  latency  p50 {lat50:7.3f} ms   p99 {lat99:7.3f} ms")
    print(f"raw Zenoh pub/sub round trip (baseline, {len(rtt)} rounds):")
    print(f"  rtt      p50 {rtt50:7.3f} ms   p99 {rtt99:7.3f} ms")
    print("ratios to the raw round trip:")
    print(f"  jitter/rtt   p50 {jit50 / rtt50:6.2f}   p99 {jit99 / rtt99:6.2f}")
    print(f"  latency/rtt  p50 {lat50 / rtt50:6.2f}   p99 {lat99 / rtt99:6.2f}")


if __name__ == "__main__":
    main()
