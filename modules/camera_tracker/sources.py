"""Frames from files and devices, for the offline `cgda track` and for the module without a bus camera.

A video file, a folder of images (sorted by name, numbers in natural order; an optional folder of
16-bit depth PNGs with matching order), or a camera device index. Frames come out RGB.
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm"}


class SourceError(ValueError):
    """A source that cannot be opened or read; names the path or device."""


@dataclass(frozen=True)
class Frame:
    rgb: np.ndarray
    depth: np.ndarray | None
    stamp: float          # s: index / fps for a video or folder, wall time for a device
    index: int


def _natural(path: Path) -> list[int | str]:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", path.name)]


def _images(folder: Path) -> list[Path]:
    files = sorted((p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES), key=_natural)
    if not files:
        raise SourceError(f"{folder}: no images ({', '.join(sorted(IMAGE_SUFFIXES))})")
    return files


def is_device(source: str | Path) -> bool:
    """A camera device index ("0") or node ("/dev/video0"), as opposed to a file or folder."""
    text = str(source)
    return text.isdigit() or text.startswith("/dev/video")


def open_frames(source: str | Path, depth_folder: Path | None = None, fps: float = 30.0) -> Iterator[Frame]:
    """Frames of a video file, an image folder or a device ("0", "/dev/video0")."""
    text = str(source)
    if is_device(text):
        return _capture(int(text) if text.isdigit() else text, live=True, fps=fps)
    path = Path(source)
    if path.is_dir():
        return _folder(path, depth_folder, fps)
    if not path.is_file():
        raise SourceError(f"{path}: no such video file or image folder")
    if depth_folder is not None:
        raise SourceError(f"{path}: a depth folder goes with an image folder, not a video")
    return _capture(str(path), live=False, fps=fps)


def _folder(folder: Path, depth_folder: Path | None, fps: float) -> Iterator[Frame]:
    files = _images(folder)
    depths = _images(depth_folder) if depth_folder is not None else None
    if depths is not None and len(depths) != len(files):
        raise SourceError(f"{depth_folder}: {len(depths)} depth images for {len(files)} colour images in {folder}")

    def frames() -> Iterator[Frame]:
        for i, f in enumerate(files):
            bgr = cv2.imread(str(f), cv2.IMREAD_COLOR)
            if bgr is None:
                raise SourceError(f"{f}: not a readable image")
            depth = None
            if depths is not None:
                depth = cv2.imread(str(depths[i]), cv2.IMREAD_UNCHANGED)
                if depth is None or depth.dtype != np.uint16 or depth.ndim != 2:
                    raise SourceError(f"{depths[i]}: depth must be a single-channel 16-bit image (mm)")
            yield Frame(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), depth, i / fps, i)
    return frames()


def _capture(target: int | str, live: bool, fps: float) -> Iterator[Frame]:
    cap = cv2.VideoCapture(target)
    if not cap.isOpened():
        raise SourceError(f"{target}: cannot open {'camera device' if live else 'video file'}")

    rate = cap.get(cv2.CAP_PROP_FPS) or fps

    def frames() -> Iterator[Frame]:
        try:
            i = 0
            while True:
                ok, bgr = cap.read()
                if not ok:
                    if live:
                        raise SourceError(f"{target}: the camera stopped delivering frames")
                    return
                stamp = time.time() if live else i / rate
                yield Frame(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), None, stamp, i)
                i += 1
        finally:
            cap.release()
    return frames()
