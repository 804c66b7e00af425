"""The tracker module between real processes: rendered RGB-D frames in, features out, bad frames survived."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from shared.sim.camera import Primitive
from shared.contracts.camera import Image
from shared.contracts.tracker import Features
from tests.support import wait_until

from .rendered import YELLOW, YELLOW_HSV, camera, config, pose

pytestmark = pytest.mark.timeout(60)


def _images(rgb: np.ndarray, depth: np.ndarray, stamp: float) -> tuple[Image, Image]:
    h, w = depth.shape
    return (Image(width=w, height=h, encoding="rgb8", data=rgb, stamp=stamp, frame="xtion"),
            Image(width=w, height=h, encoding="mono16", data=depth, stamp=stamp, frame="xtion"))


def test_module_tracks_bus_frames_with_their_stamps_and_survives_bad_ones(bus, tmp_path: Path) -> None:
    cam = camera()
    cfg = config([{"name": "marker", "colour": YELLOW_HSV, "depth_offset": 28}], cam=cam)
    (tmp_path / "t.yaml").write_text(cfg.model_dump_json())           # JSON is YAML
    bus.spawn("-m", "modules.camera_tracker", "--tracker", str(tmp_path / "t.yaml"), "--debug-every", "1",
              name="camera_tracker")
    node = bus.node()
    rgb_pub = node.publisher("teoSim/xtion/rgb", Image, latched=False)
    depth_pub = node.publisher("teoSim/xtion/depth", Image, latched=False)
    feats = node.subscriber("tracker/marker/features", Features, depth=16, latched=False)
    debug = node.subscriber("tracker/debug", Image, latched=False)
    assert rgb_pub.wait_matching(5) and depth_pub.wait_matching(5)
    rpc = node.client("camera_tracker/rpc")

    def send(rgb_img: Image, depth_img: Image) -> None:
        rgb_pub.put(rgb_img)
        depth_pub.put(depth_img)

    centre = (1.0, 0.1, 0.7)
    rgb, depth = cam.render([Primitive("sphere", np.array([0.04]), pose(*centre), YELLOW)])
    empty_rgb, empty_depth = cam.render([])
    send(*_images(rgb, depth, 100.0))
    f = feats.recv(timeout=5)
    assert f is not None and f.valid and f.stamp == 100.0 and f.object == "marker"
    got = dict(zip(f.names, f.values))
    assert np.linalg.norm([got["X"], got["Y"], got["Z"]] - np.array(centre) * 1000) < 10
    units = dict(zip(f.names, f.units))                                # one unit per name, as the schema says
    assert len(f.units) == len(f.names) == f.values.size
    assert units["X"] == units["Y"] == units["Z"] == "mm" and units["area"] == "px2" and units["hue"] == "hue"
    assert debug.recv(timeout=5) is not None

    send(*_images(empty_rgb, empty_depth, 101.0))                      # nothing there: invalid, NaN
    f = feats.recv(timeout=5)
    assert f is not None and not f.valid and f.stamp == 101.0 and np.isnan(f.values).all()

    # a corrupt colour image, a depth image of the wrong size, and bytes that are not a message, one
    # at a time: megabyte frames sent in a burst may be dropped by Zenoh, as a camera stream may be
    good_rgb, good_depth = _images(rgb, depth, 102.0)
    send(Image(width=640, height=480, encoding="rgb8", data=rgb[:10], stamp=102.0), good_depth)
    assert wait_until(lambda: rpc.call("status")["bad_frames"] == 1, 5)
    send(_images(rgb, depth, 103.0)[0], Image(width=320, height=240, encoding="mono16",
                                                   data=depth[::2, ::2].copy(), stamp=103.0))
    assert wait_until(lambda: rpc.call("status")["bad_frames"] == 2, 5)
    node.session.put("teoSim/xtion/rgb", b"\x93garbage", encoding="application/msgpack;cgda.Image/1")
    assert wait_until(lambda: rpc.call("status")["rejected"] == {"rgb": 1, "depth": 0}, 5)
    send(*_images(rgb, depth, 104.0))
    f = feats.recv(timeout=5)
    assert f is not None and f.valid and f.stamp == 104.0             # still tracking after all that
    status = rpc.call("status")
    assert status["bad_frames"] == 2 and status["frames"] == 3 and status["seen"] == {"marker": 2}


def test_module_refuses_to_start_on_a_bad_config_or_missing_video(bus, tmp_path: Path) -> None:
    (tmp_path / "t.yaml").write_text("objects: [{name: m, colour: {hsv: [{lo: [0, 0, 0], hi: [200, 255, 255]}]}}]")
    proc = bus.spawn("-m", "modules.camera_tracker", "--tracker", str(tmp_path / "t.yaml"))
    out = bus.output(proc, wait=20)
    assert proc.returncode == 1 and "t.yaml:1: objects[0].colour.hsv[0]: H range [0, 200]" in out
    (tmp_path / "ok.yaml").write_text("camera: {depth: false}\nobjects: [{name: m, colour: {algorithm: redMinusGreen}}]")
    proc = bus.spawn("-m", "modules.camera_tracker", "--tracker", str(tmp_path / "ok.yaml"),
                     "--source", str(tmp_path / "missing.avi"))
    out = bus.output(proc, wait=20)
    assert proc.returncode == 1 and "missing.avi: no such video file or image folder" in out


def test_module_tracks_an_image_folder_and_ends_with_it(bus, tmp_path: Path) -> None:
    import cv2

    cam = camera()
    (tmp_path / "frames").mkdir()
    for i, y in enumerate((0.2, 0.1, 0.0, -0.1)):
        rgb, _ = cam.render([Primitive("sphere", np.array([0.05]), pose(1.0, y, 0.8), YELLOW)])
        cv2.imwrite(str(tmp_path / "frames" / f"{i}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    (tmp_path / "t.yaml").write_text("camera: {depth: false}\nobjects: [{name: ball, colour: {hsv: "
                                     "[{lo: [20, 150, 150], hi: [35, 255, 255]}]}, features: [u]}]\n")
    node = bus.node()
    got: list[Features] = []
    node.subscriber("tracker/ball/features", Features, latched=False, on_message=got.append)
    proc = bus.spawn("-m", "modules.camera_tracker", "--tracker", str(tmp_path / "t.yaml"), "--source",
                     str(tmp_path / "frames"), "--fps", "10")
    assert proc.wait(timeout=20) == 0
    assert [round(f.stamp, 3) for f in got] == [0.0, 0.1, 0.2, 0.3]
    us = [f.values[0] for f in got]
    assert us == sorted(us) and us[0] < 319.5 < us[-1]                 # left to right as y decreases
