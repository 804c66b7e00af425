"""Our bus layer against raw zenoh-python, measured side by side in one run.

- 1 kB pub/sub round trip between two processes (p50, p99): our Publisher/Subscriber (typed
  msgspec codec, schema check, header) against raw Zenoh passing bytes, and against raw Zenoh
  with the same message packed and unpacked by msgpack on both sides (what a plain client does);
- word RPC round trip: raw `Querier.get` vs our RpcClient.call;
- a 640×480×3 image stream at 30 Hz for 10 s: rate and drops.
Prints ratios; the issue's targets are ours/raw ≤ 1.25 at 1 kB and ≥ 30 Hz with no drop.

    .venv/bin/python benchmarks/bus_latency.py [--rounds 2000] [--image-seconds 10]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import msgpack
import numpy as np
import zenoh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from shared.bus import BusSettings, Node, Vocabulary, free_endpoint, messages as m  # noqa: E402



def raw_config(listen: str | None, connect: str | None) -> zenoh.Config:
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps([listen] if listen else ["tcp/127.0.0.1:0"]))
    cfg.insert_json5("connect/endpoints", json.dumps([connect] if connect else []))
    return cfg


# -- the far side of each measurement, run as a separate process -------------------------------
def pong_raw(endpoint: str) -> None:
    with zenoh.open(raw_config(None, endpoint)) as s:
        pub = s.declare_publisher("bench/pong", express=True)
        s.declare_subscriber("bench/ping", lambda sample: pub.put(sample.payload))
        s.declare_queryable("bench/rpc", lambda q: q.reply("bench/rpc", q.payload))
        sys.stdin.read()   # until the parent closes our stdin


def pong_msgpack(endpoint: str) -> None:
    """What a plain zenoh-python + msgpack module does with each sample: decode, encode, send."""
    seq = iter(range(10**9))
    with zenoh.open(raw_config(None, endpoint)) as s:
        pub = s.declare_publisher("bench/pong", express=True)

        def echo(sample: zenoh.Sample) -> None:
            body = msgpack.unpackb(sample.payload.to_bytes())
            pub.put(msgpack.packb(body), attachment=msgpack.packb([1, next(seq), time.time_ns(), "pong"]))

        s.declare_subscriber("bench/ping", echo)
        s.declare_queryable("bench/rpc", lambda q: q.reply("bench/rpc", msgpack.packb(
            {"ok": True, "value": msgpack.unpackb(q.payload.to_bytes())["words"][1], "error": ""})))
        sys.stdin.read()


def pong_ours(endpoint: str) -> None:
    with Node("pong", BusSettings(connect=(endpoint,))) as node:
        pub = node.publisher("bench/pong", m.Event, latched=False)
        node.subscriber("bench/ping", m.Event, on_message=pub.put, latched=False)
        voc = Vocabulary()
        voc.add("echo", lambda payload: payload)
        node.serve("bench/rpc", voc)
        sys.stdin.read()


def percentiles(samples: list[float]) -> tuple[float, float]:
    a = np.array(samples) * 1e6
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def timed(round_trip, rounds: int, warmup: int) -> list[float]:
    """Seconds per call of `round_trip`, after `warmup` calls that are not counted."""
    for _ in range(warmup):
        round_trip()
    out = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        round_trip()
        out.append(time.perf_counter() - t0)
    return out


PONG_CPU = 0
"""The core the far side runs on; the measuring side is pinned to core 0. Where the two processes
run decides a round trip more than anything else (about 60 µs on one core, 180 µs across two,
for raw Zenoh alike), so every contender is measured with the same placement."""


def spawn(kind: str, endpoint: str) -> subprocess.Popen[str]:
    return subprocess.Popen(["taskset", "-c", str(PONG_CPU), sys.executable, __file__, "--serve", kind, endpoint],
                            stdin=subprocess.PIPE, text=True)


def measure_raw(endpoint: str, rounds: int, codec: bool = False) -> tuple[list[float], list[float]]:
    """Bytes through zenoh-python; with `codec`, the same 1 kB message packed and unpacked with
    msgpack on both sides, as a client with no project code would (tests/bus/plain_client.py)."""
    proc = spawn("msgpack" if codec else "raw", endpoint)
    try:
        with zenoh.open(raw_config(endpoint, None)) as s:
            sub = s.declare_subscriber("bench/pong", zenoh.handlers.FifoChannel(64))
            pub = s.declare_publisher("bench/ping", express=True)
            querier = s.declare_querier("bench/rpc", timeout=5)
            while not (pub.matching_status.matching and querier.matching_status.matching):
                time.sleep(0.01)
            body = {"kind": "ping", "source": "ping", "text": "x" * 990, "data": {}, "stamp": 0.0}
            payload = msgpack.packb(body) if codec else bytes(1024)
            for _ in range(50):                       # until the pong's publisher sees us
                pub.put(payload)
                if sub.try_recv() is not None:
                    break
                time.sleep(0.05)
            while sub.try_recv() is not None:
                pass
            if not codec:
                return (timed(lambda: (pub.put(payload), sub.recv()), rounds, 200),
                        timed(lambda: list(querier.get(payload=payload)), rounds // 4, 50))
            seq = iter(range(10**9))

            def ping() -> None:
                pub.put(msgpack.packb(body), attachment=msgpack.packb([1, next(seq), time.time_ns(), "ping"]))
                msgpack.unpackb(sub.recv().payload.to_bytes())

            def call() -> None:
                reply = next(iter(querier.get(payload=msgpack.packb({"words": ["echo", "x" * 1000]}))))
                msgpack.unpackb(reply.ok.payload.to_bytes())

            return timed(ping, rounds, 200), timed(call, rounds // 4, 50)
    finally:
        proc.stdin.close()
        proc.wait(timeout=10)


def measure_ours(endpoint: str, rounds: int) -> tuple[list[float], list[float]]:
    proc = spawn("ours", endpoint)
    try:
        with Node("ping", BusSettings(connect=(), listen=(endpoint,))) as node:
            sub = node.subscriber("bench/pong", m.Event, depth=64, latched=False)
            pub = node.publisher("bench/ping", m.Event, latched=False)
            client = node.client("bench/rpc", timeout=5)
            msg = m.Event(kind="ping", source="ping", text="x" * 990)    # ≈ 1 kB on the wire
            assert pub.wait_matching(10)
            for _ in range(50):
                pub.put(msg)
                if sub.recv(timeout=0.05) is not None:
                    break
            while sub.recv(timeout=0.01) is not None:
                pass
            text = "x" * 1000
            return (timed(lambda: (pub.put(msg), sub.recv()), rounds, 200),
                    timed(lambda: client.call("echo", text), rounds // 4, 50))
    finally:
        proc.stdin.close()
        proc.wait(timeout=10)


def image_stream(seconds: float) -> tuple[float, int, int]:
    """Publishes 640×480×3 frames at 30 Hz from this process; a second process counts them."""
    endpoint = free_endpoint()
    counter = subprocess.Popen([sys.executable, __file__, "--serve", "images", endpoint],
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        with Node("camera", BusSettings(connect=(), listen=(endpoint,))) as node:
            pub = node.publisher("bench/rgb", m.Image, latched=False)
            assert pub.wait_matching(10)
            time.sleep(0.2)
            frame = np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8)
            sent, t0 = 0, time.monotonic()
            while (now := time.monotonic()) - t0 < seconds:
                pub.put(m.Image(width=640, height=480, encoding="rgb8", data=frame, stamp=now))
                sent += 1
                time.sleep(max(0.0, t0 + sent / 30.0 - time.monotonic()))
            time.sleep(0.5)
        counter.stdin.close()
        received, first, last = map(float, counter.stdout.read().split())
        return (received - 1) / (last - first) if received > 1 else 0.0, sent, int(received)
    finally:
        counter.wait(timeout=10)


def count_images(endpoint: str) -> None:
    with Node("viewer", BusSettings(connect=(endpoint,))) as node:
        stamps: list[float] = []
        node.subscriber("bench/rgb", m.Image, depth=1024, on_message=lambda img: stamps.append(img.stamp),
                        latched=False)
        sys.stdin.read()
        print(len(stamps), stamps[0] if stamps else 0, stamps[-1] if stamps else 0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rounds", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=4)
    p.add_argument("--image-seconds", type=float, default=10.0)
    p.add_argument("--serve", nargs=2, metavar=("KIND", "ENDPOINT"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.serve:
        {"raw": pong_raw, "msgpack": pong_msgpack, "ours": pong_ours, "images": count_images}[args.serve[0]](args.serve[1])
        return
    global PONG_CPU
    cpus = os.sched_getaffinity(0)
    for placement, pong_cpu in (("both on one core", 0), ("one core each", 1)):
        if pong_cpu not in cpus:
            continue
        PONG_CPU = pong_cpu
        os.sched_setaffinity(0, {0})
        runs: dict[str, list[tuple[list[float], list[float]]]] = {"raw": [], "raw+msgpack": [], "ours": []}
        for _ in range(args.repeats):      # interleaved, so all sides see the same machine load
            runs["raw"].append(measure_raw(free_endpoint(), args.rounds))
            runs["raw+msgpack"].append(measure_raw(free_endpoint(), args.rounds, codec=True))
            runs["ours"].append(measure_ours(free_endpoint(), args.rounds))
        os.sched_setaffinity(0, cpus)
        print(f"{placement}: medians of {args.repeats} interleaved runs; µs")
        for what, index in (("1 kB pub/sub RTT", 0), ("RPC round trip  ", 1)):
            (o50, o99) = np.median([percentiles(r[index]) for r in runs["ours"]], axis=0)
            for base in ("raw", "raw+msgpack"):
                (r50, r99) = np.median([percentiles(r[index]) for r in runs[base]], axis=0)
                print(f"  {what}  {base:<12} p50 {r50:7.1f} p99 {r99:7.1f} | ours p50 {o50:7.1f} p99 {o99:7.1f}"
                      f" | ratio p50 {o50 / r50:.2f} p99 {o99 / r99:.2f}")
    rate, sent, received = image_stream(args.image_seconds)
    print(f"640×480×3 images       {rate:.1f} Hz received over {args.image_seconds:g} s;"
          f" sent {sent}, received {received}, dropped {sent - received}")


if __name__ == "__main__":
    main()
