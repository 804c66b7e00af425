"""Camera tracker throughput against bare OpenCV, side by side in one run.

- processing: frames/s of `Tracker.process` on a rendered 640×480 RGB-D frame (marker, two
  blocks, the 16-square paint wall: 3 objects with 3-D centroids, 1 surface, 13 derived features)
  against the bare baseline — `cv2.cvtColor` + one `cv2.inRange` + `cv2.moments` per object;
- end to end: frames published on the bus at the camera's rate to a tracker module process,
  counting frames tracked and dropped.
The issue's targets: ≥ 200 frames/s of processing; no dropped frame at the camera's rate.

    .venv/bin/python benchmarks/tracker_fps.py [--frames 500] [--rate 30] [--seconds 5]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from modules.camera_tracker.config import TrackerConfig, load_config  # noqa: E402
from modules.camera_tracker.tracker import Tracker  # noqa: E402
from shared.sim.camera import DepthCamera, Primitive  # noqa: E402
from shared.scene import CameraSpec  # noqa: E402
from shared.bus import BusSettings, Node  # noqa: E402
from shared.contracts.camera import Image  # noqa: E402
from shared.contracts.tracker import Features  # noqa: E402
from shared.bus import free_endpoint  # noqa: E402


def _at(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def scene() -> tuple[DepthCamera, np.ndarray, np.ndarray]:
    cam = DepthCamera(CameraSpec(position=(0.0, 0.0, 0.8)))
    prims = [Primitive("box", np.array([0.01, 0.19, 0.19]), _at(1.4, 0.2 * (c - 1.5), 0.8 + 0.2 * (r - 1.5)),
                       (0, 0, 255) if (r + c) % 3 == 0 else (200, 200, 200)) for r in range(4) for c in range(4)]
    prims += [Primitive("sphere", np.array([0.03]), _at(1.0, 0.05, 0.85), (255, 220, 0)),
              Primitive("box", np.array([0.06] * 3), _at(1.0, 0.2, 0.6), (220, 0, 0)),
              Primitive("box", np.array([0.06] * 3), _at(1.0, -0.2, 0.6), (0, 200, 0))]
    rgb, depth = cam.render(prims)
    return cam, rgb, depth


def config(cam: DepthCamera) -> TrackerConfig:
    blocks = load_config(ROOT / "modules" / "camera_tracker" / "configs" / "blocks.yaml")
    grey = {"hsv": [{"lo": [0, 0, 150], "hi": [180, 30, 230]}]}
    blue = {"hsv": [{"lo": [110, 120, 120], "hi": [130, 255, 255]}]}
    return TrackerConfig.model_validate({
        **blocks.model_dump(), "extrinsics": cam.pose.tolist(),
        "objects": [*blocks.model_dump()["objects"],
                    {"name": "marker", "colour": {"hsv": [{"lo": [20, 150, 150], "hi": [35, 255, 255]}]}}],
        "surfaces": [{"name": "wall", "bare": grey, "paint": blue}]})


def baseline(rgb: np.ndarray, ranges: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[float, float]]:
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    out = []
    for lo, hi in ranges:
        mo = cv2.moments(cv2.inRange(hsv, lo, hi), binaryImage=True)
        out.append((mo["m10"] / mo["m00"], mo["m01"] / mo["m00"]))
    return out


def fps(fn, frames: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(frames):
        fn()
    return frames / (time.perf_counter() - t0)


def end_to_end(cam: DepthCamera, rgb: np.ndarray, depth: np.ndarray, cfg: TrackerConfig, rate: float,
               seconds: float) -> dict[str, float]:
    endpoint, ns = free_endpoint(), f"bench-{uuid.uuid4().hex[:8]}"
    settings = BusSettings(connect=(endpoint,), namespace=ns)
    router = Node("bench-router", BusSettings(mode="router", listen=(endpoint,), connect=(), namespace=ns),
                  presence=False)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "tracker.yaml"
        path.write_text(cfg.model_dump_json())
        proc = subprocess.Popen([sys.executable, "-m", "modules.camera_tracker", "--tracker", str(path),
                                 "--debug-every", "0"], cwd=ROOT,
                                env={**os.environ, **settings.to_env(), "PYTHONPATH": str(ROOT)},
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        node = Node("bench-camera", settings)
        try:
            presence = node.watch_presence()
            presence.wait(lambda alive: "camera_tracker" in alive, 20)
            rgb_pub = node.publisher("teoSim/xtion/rgb", Image, latched=False)
            depth_pub = node.publisher("teoSim/xtion/depth", Image, latched=False)
            got: list[float] = []
            node.subscriber("tracker/marker/features", Features, latched=False,
                            on_message=lambda f: got.append(f.stamp))
            if not (rgb_pub.wait_matching(5) and depth_pub.wait_matching(5)):
                raise RuntimeError("the tracker module does not subscribe to the image keys")
            n = int(rate * seconds)
            next_t = time.monotonic()
            for i in range(n):
                stamp = float(i)
                rgb_pub.put(Image(width=640, height=480, encoding="rgb8", data=rgb, stamp=stamp))
                depth_pub.put(Image(width=640, height=480, encoding="mono16", data=depth, stamp=stamp))
                next_t += 1.0 / rate
                time.sleep(max(0.0, next_t - time.monotonic()))
            deadline = time.monotonic() + 3
            while len(got) < n and time.monotonic() < deadline:
                time.sleep(0.01)
            status = node.client("camera_tracker/rpc").call("status")
        finally:
            node.close()
            proc.terminate()
            proc.wait(timeout=5)
            router.close()
    return {"sent": n, "tracked": len(set(got)), "dropped": n - len(set(got)), "unpaired": status["unpaired"]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=500)
    p.add_argument("--rate", type=float, default=30.0, help="camera rate for the end-to-end run (Hz)")
    p.add_argument("--seconds", type=float, default=5.0)
    a = p.parse_args()
    cam, rgb, depth = scene()
    cfg = config(cam)
    tracker = Tracker(cfg)
    ranges = [(np.array([0, 150, 100]), np.array([8, 255, 255])), (np.array([50, 150, 100]), np.array([70, 255, 255])),
              (np.array([20, 150, 150]), np.array([35, 255, 255])), (np.array([110, 120, 120]), np.array([130, 255, 255]))]
    obs = {o.name: o for o in tracker.process(rgb, depth)}
    assert all(o.valid for o in obs.values()), "benchmark scene not fully seen"
    ours = fps(lambda: tracker.process(rgb, depth), a.frames)
    bare = fps(lambda: baseline(rgb, ranges), a.frames)
    print(f"processing 640x480, {len(cfg.objects)} objects + 1 surface + {len(cfg.derived[0].features)} derived:")
    print(f"  bare cvtColor+inRange+moments: {bare:8.1f} frames/s")
    print(f"  Tracker.process:               {ours:8.1f} frames/s   ratio ours/bare = {ours / bare:.2f} "
          f"(target >= 200 frames/s: {'met' if ours >= 200 else 'NOT met'})")
    e2e = end_to_end(cam, rgb, depth, cfg, a.rate, a.seconds)
    print(f"end to end at {a.rate:g} Hz for {a.seconds:g} s: sent {e2e['sent']}, tracked {e2e['tracked']}, "
          f"dropped {e2e['dropped']} (unpaired {e2e['unpaired']})")


if __name__ == "__main__":
    main()
