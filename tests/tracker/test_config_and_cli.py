"""Tracker config errors name file, line and field; `cgda track` on a video and on an image folder."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from modules.camera_tracker.config import ConfigError, load_config
from shared.sim.camera import Primitive

from .rendered import YELLOW, camera, pose

ROOT = Path(__file__).resolve().parents[2]
CONFIG = """camera: {depth: false}
objects:
  - name: marker
    colour:
      hsv:
        - {lo: [20, 150, 150], hi: [35, 255, 255]}
    features: [u, v, area]
"""


@pytest.mark.parametrize("text,expected", [
    (CONFIG.replace("lo: [20", "lo: [40"), r":6: objects\[0\]\.colour\.hsv\[0\]: .*H range \[40, 35\]"),
    (CONFIG.replace("hi: [35, 255, 255]", "hi: [35, 300, 255]"), r":6: objects\[0\]\.colour\.hsv\[0\]: .*S range"),
    (CONFIG.replace("[u, v, area]", "[u, X]"), r"unknown feature\(s\) \['X'\].*X Y Z need camera\.depth: true"),
    (CONFIG.replace("hsv:\n        - {lo: [20, 150, 150], hi: [35, 255, 255]}", "algorithm: pinkMinusRed"),
     r":5: objects\[0\]\.colour\.algorithm"),
    (CONFIG + "derived:\n  - {name: d, features: [{name: q, op: distance, a: marker, b: ghost}]}\n",
     r"'marker' is not an object \(blobs: 1\) with X Y Z"),
    ("objects: [{name: 'a/b', colour: {algorithm: redMinusGreen}}]", r"invalid object name 'a/b'"),
])
def test_bad_config_is_reported_with_file_line_and_field(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "t.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=expected) as info:
        load_config(path)
    assert str(path) in str(info.value)


def _video(path: Path, xs: list[float]) -> None:
    """A video of a yellow ball at root y = xs[i] in front of the rendered camera (no depth)."""
    cam = camera()
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (640, 480))
    assert writer.isOpened()
    for y in xs:
        rgb, _ = cam.render([Primitive("sphere", np.array([0.05]), pose(1.0, y, 0.8), YELLOW)])
        writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    writer.release()


def _cgda(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", "from modules.cli import main; main()", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)


@pytest.mark.timeout(60)
def test_cgda_track_a_video_prints_features_per_frame_as_json(tmp_path: Path) -> None:
    (tmp_path / "c.yaml").write_text(CONFIG)
    _video(tmp_path / "v.avi", [0.2, 0.0, -0.2])
    r = _cgda("track", str(tmp_path / "v.avi"), "--config", str(tmp_path / "c.yaml"), "--json")
    assert r.returncode == 0, r.stderr
    frames = json.loads(r.stdout)["frames"]
    assert [f["index"] for f in frames] == [0, 1, 2]
    us = [f["objects"]["marker"]["features"]["u"] for f in frames]
    assert all(f["objects"]["marker"]["valid"] for f in frames)
    assert us[0] < 319.5 - 80 and abs(us[1] - 319.5) < 3 and us[2] > 319.5 + 80   # root +y is image left
    assert abs(frames[1]["stamp"] - 1 / 25) < 1e-6


@pytest.mark.timeout(60)
def test_cgda_track_an_image_folder_with_depth_writes_a_file(tmp_path: Path) -> None:
    cam = camera()
    (tmp_path / "rgb").mkdir()
    (tmp_path / "depth").mkdir()
    for i, z in enumerate((0.7, 0.9)):
        rgb, depth = cam.render([Primitive("sphere", np.array([0.04]), pose(1.0, 0.0, z), YELLOW)])
        cv2.imwrite(str(tmp_path / "rgb" / f"f{i}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(tmp_path / "depth" / f"f{i}.png"), depth)
    (tmp_path / "c.yaml").write_text(CONFIG.replace("{depth: false}", "{depth: true}")
                                     .replace("[u, v, area]", "[Z]") + "    depth_offset: 28\n"
                                     + f"extrinsics: {cam.pose.tolist()}\n")
    out = tmp_path / "features.txt"
    r = _cgda("track", str(tmp_path / "rgb"), "--config", str(tmp_path / "c.yaml"), "--depth",
              str(tmp_path / "depth"), "--output", str(out))
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    assert len(lines) == 2 and lines[0].startswith("frame 0 t=0.000 | marker: Z=")
    zs = [float(line.split("Z=")[1]) for line in lines]
    assert abs(zs[0] - 700) < 10 and abs(zs[1] - 900) < 10


def test_cgda_track_a_missing_video_or_bad_config_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / "c.yaml").write_text(CONFIG)
    r = _cgda("track", str(tmp_path / "nope.mp4"), "--config", str(tmp_path / "c.yaml"))
    assert r.returncode == 2 and f"error: {tmp_path / 'nope.mp4'}: no such video file or image folder" in r.stderr
    (tmp_path / "bad.yaml").write_text("objects: [{name: m}]\n")
    r = _cgda("track", str(tmp_path), "--config", str(tmp_path / "bad.yaml"))
    assert r.returncode == 2 and "bad.yaml:1: objects[0].colour: Field required" in r.stderr
