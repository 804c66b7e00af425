"""Our bus layer against raw zenoh-python, measured side by side in one run.

- 1 kB pub/sub round trip between two processes (p50, p99): our Publisher/Subscriber (typed
  msgspec codec, schema check, header) against raw Zenoh passing bytes, and against raw Zenoh
  with the same message packed and unpacked by msgpack on both sides (what a plain client does);
- word RPC round trip: raw `Querier.get` vs our RpcClient.call;
- a 640×480×3 image stream at 30 Hz for 10 s: rate and drops.
Every contender is measured in three placements (both processes on one core, one core each, where
the scheduler puts them) and every echo is checked to be the answer to the ping just sent.
Prints ratios; the issue's targets are ours/raw ≤ 1.25 at 1 kB and ≥ 30 Hz with no drop.

    .venv/bin/python benchmarks/bus_latency.py [--rounds 1000] [--repeats 8] [--image-seconds 10]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import msgpack
import numpy as np
import zenoh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from shared.bus import BusSettings, Node, Vocabulary, free_endpoint, messages as m  # noqa: E402
from shared.contracts.camera import Image  # noqa: E402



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
        voc = Vocabulary(status=lambda: {})
        voc.add("echo", lambda payload: payload)
        node.serve("bench/rpc", voc)
        sys.stdin.read()


def percentiles(samples: list[float]) -> tuple[float, float]:
    a = np.array(samples) * 1e6
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def timed(round_trip: Callable[[int], None], rounds: int, warmup: int) -> list[float]:
    """Seconds per call of `round_trip(i)`, after `warmup` calls that are not counted."""
    for i in range(warmup):
        round_trip(i)
    out = []
    for i in range(warmup, warmup + rounds):
        t0 = time.perf_counter()
        round_trip(i)
        out.append(time.perf_counter() - t0)
    return out


def check(sent: int, echoed: int) -> None:
    """Each ping carries its number and must come back as that number: a stale echo left in the
    queue would pipeline the loop and report half a round trip (earlier raw figures did)."""
    if echoed != sent:
        raise RuntimeError(f"ping {sent} got the echo of {echoed}")


def settle(send: Callable[[], None], poll: Callable[[], object]) -> None:
    """One warm-up for every contender: send until an echo comes back, 50 ms apart, then drain.

    Polling right after sending matters: a try that polled before its sleep could leave the echo
    of an earlier try in the queue after the drain, and the loop then ran one ping ahead.
    """
    for _ in range(100):                      # until the pong's publisher sees us
        send()
        time.sleep(0.05)
        if poll() is not None:
            break
    else:
        raise RuntimeError("the pong process never answered")
    while poll() is not None:
        pass


PONG_CPUS: set[int] | None = None
"""Where the far side runs (None: wherever the scheduler puts it). Placement decides a round trip
more than anything else, for raw Zenoh alike, so every contender is measured in each placement."""


def spawn(kind: str, endpoint: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, __file__, "--serve", kind, endpoint], stdin=subprocess.PIPE, text=True,
                            preexec_fn=(lambda: os.sched_setaffinity(0, PONG_CPUS)) if PONG_CPUS else None)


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
            body = {"kind": "ping", "source": "ping", "text": "x" * 990, "data": {}, "stamp": -1.0}
            settle(lambda: pub.put(msgpack.packb(body) if codec else bytes(1024)), sub.try_recv)
            if not codec:
                def ping_bytes(i: int) -> None:
                    pub.put(i.to_bytes(8, "little") + bytes(1016))
                    check(i, int.from_bytes(sub.recv().payload.to_bytes()[:8], "little"))

                return (timed(ping_bytes, rounds, 200),
                        timed(lambda i: list(querier.get(payload=bytes(1024))), rounds // 4, 50))

            def ping(i: int) -> None:
                body["stamp"] = float(i)
                pub.put(msgpack.packb(body), attachment=msgpack.packb([1, i, time.time_ns(), "ping"]))
                check(i, int(msgpack.unpackb(sub.recv().payload.to_bytes())["stamp"]))

            def call(i: int) -> None:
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
            text = "x" * 990                                              # ≈ 1 kB on the wire
            assert pub.wait_matching(10)
            settle(lambda: pub.put(m.Event(kind="ping", source="ping", text=text, stamp=-1.0)),
                   lambda: sub.recv(timeout=0))

            def ping(i: int) -> None:
                pub.put(m.Event(kind="ping", source="ping", text=text, stamp=float(i)))
                check(i, int(sub.recv().stamp))

            return (timed(ping, rounds, 200), timed(lambda i: client.call("echo", text), rounds // 4, 50))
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
            pub = node.publisher("bench/rgb", Image, latched=False)
            assert pub.wait_matching(10)
            time.sleep(0.2)
            frame = np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8)
            sent, t0 = 0, time.monotonic()
            while (now := time.monotonic()) - t0 < seconds:
                pub.put(Image(width=640, height=480, encoding="rgb8", data=frame, stamp=now))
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
        node.subscriber("bench/rgb", Image, depth=1024, on_message=lambda img: stamps.append(img.stamp),
                        latched=False)
        sys.stdin.read()
        print(len(stamps), stamps[0] if stamps else 0, stamps[-1] if stamps else 0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rounds", type=int, default=1000)
    p.add_argument("--repeats", type=int, default=8, help="connections per contender and placement")
    p.add_argument("--image-seconds", type=float, default=10.0)
    p.add_argument("--serve", nargs=2, metavar=("KIND", "ENDPOINT"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.serve:
        {"raw": pong_raw, "msgpack": pong_msgpack, "ours": pong_ours, "images": count_images}[args.serve[0]](args.serve[1])
        return
    global PONG_CPUS
    cpus = os.sched_getaffinity(0)
    first, last = min(cpus), max(cpus)
    placements = [("both on one core", {first}, {first}), ("one core each", {first}, {last}),
                  ("unpinned", cpus, None)]
    for placement, ping_cpus, PONG_CPUS in placements:
        if placement == "one core each" and first == last:
            continue
        os.sched_setaffinity(0, ping_cpus)   # before any session opens: Zenoh's threads inherit it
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
