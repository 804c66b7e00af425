"""The camera tracker module: images from the bus (or a file / device) → `tracker/<object>/features`.

A thin shell over `Tracker`: it pairs colour and depth frames by their stamp, publishes one
Features message per object, surface and derived group for every frame with the image's stamp,
and an annotated debug image on `tracker/debug` every `--debug-every` frames. A frame it cannot
use (corrupt, wrong size) is counted, logged once per burst and skipped; the module keeps running.
"""
from __future__ import annotations

import argparse
from collections import deque
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from shared.contracts import keys
from shared.contracts.camera import Image
from shared.contracts.tracker import Features
from shared.bus.node import BurstLog
from shared.module import Module

from .config import load_config
from .sources import Frame, SourceError, is_device, open_frames
from .tracker import FrameError, Observation, Tracker

PAIR_WINDOW = 4        # colour frames kept waiting for their depth frame before one is dropped


def image_array(image: Image, key: str, encoding: str) -> np.ndarray:
    """The pixels of an Image message, checked against its own width, height and encoding."""
    shape, dtype = {"rgb8": ((image.height, image.width, 3), np.uint8),
                    "mono16": ((image.height, image.width), np.uint16)}[encoding]
    if image.encoding != encoding:
        raise FrameError(f"{key}: encoding {image.encoding!r}, expected {encoding!r}")
    if image.data.shape != shape or image.data.dtype != dtype:
        raise FrameError(f"{key}: data is {image.data.shape} {image.data.dtype} but width × height × "
                         f"encoding say {shape} {np.dtype(dtype)}")
    return image.data


def features_message(o: Observation, stamp: float) -> Features:
    """The cgda.Features message of one observation: one unit per name, stamped with its frame."""
    return Features(object=o.name, names=list(o.names), values=o.values, units=list(o.units),
                    valid=o.valid, stamp=stamp)


class CameraTracker(Module):
    """Colour-region tracker: per-object features from an RGB-D stream, a video file or a camera."""
    name = "camera_tracker"
    period = 0.005

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--tracker", type=Path, required=True, help="tracker config file (YAML)")
        parser.add_argument("--rgb", default=None, help="colour image key (default <prefix>/xtion/rgb)")
        parser.add_argument("--depth", default=None, help="depth image key (default <prefix>/xtion/depth)")
        parser.add_argument("--source", default=None,
                            help="a video file, image folder or camera device index instead of the bus")
        parser.add_argument("--depth-folder", type=Path, default=None, help="16-bit depth PNGs for --source FOLDER")
        parser.add_argument("--fps", type=float, default=30.0,
                            help="frames per second played from a video file or image folder")
        parser.add_argument("--debug-every", type=int, default=5,
                            help="publish the annotated image every N frames (0: never)")

    def configure(self, args: argparse.Namespace) -> None:
        config = load_config(args.tracker)
        self.tracker = Tracker(config)
        self.depth_needed = config.camera.depth
        names = [n for o in config.objects for n in config.published(o)] + \
                [s.name for s in config.surfaces] + [d.name for d in config.derived]
        self.pubs = {n: self.node.publisher(keys.tracker_features(n), Features, latched=False) for n in names}
        self.debug_pub = self.node.publisher(keys.tracker_debug(), Image, latched=False, express=False)
        self.frames = self.bad_frames = self.unpaired = 0
        self.seen = dict.fromkeys(names, 0)
        self._warn = BurstLog(self.log)
        self._source: Iterator[Frame] | None = None
        if args.source is not None:
            self._source = open_frames(args.source, args.depth_folder, args.fps)
            if not is_device(args.source):
                self.period = 1.0 / args.fps        # a file plays at its rate; a device paces itself
            return
        self.rgb_key = args.rgb or keys.camera(self.prefix, "rgb")
        self.depth_key = args.depth or keys.camera(self.prefix, "depth")
        self.rgb_sub = self.node.subscriber(self.rgb_key, Image, depth=PAIR_WINDOW, latched=False)
        self.depth_sub = self.node.subscriber(self.depth_key, Image, depth=PAIR_WINDOW, latched=False) \
            if self.depth_needed else None
        self._pending: deque[Image] = deque()
        self._depths: dict[float, Image] = {}

    # -- periodic ------------------------------------------------------------------------------
    def update(self) -> None:
        if self._source is not None:
            self._from_source()
            return
        while (rgb := self.rgb_sub.recv(timeout=0)) is not None:
            self._pending.append(rgb)
        if self.depth_sub is not None:
            while (depth := self.depth_sub.recv(timeout=0)) is not None:
                self._depths[depth.stamp] = depth
                if len(self._depths) > PAIR_WINDOW:          # its colour frame is gone: forget it
                    del self._depths[min(self._depths)]
        while self._pending:
            rgb = self._pending[0]
            depth = self._depths.pop(rgb.stamp, None)
            if self.depth_sub is not None and depth is None:
                if len(self._pending) <= PAIR_WINDOW:
                    break                       # its depth may still be on its way
                self.unpaired += 1
                self._warn(f"{self.rgb_key}: frame at {rgb.stamp:.3f} has no depth on {self.depth_key}; dropped")
                self._pending.popleft()
                continue
            self._pending.popleft()
            self._frame(rgb, depth)

    def _frame(self, rgb: Image, depth: Image | None) -> None:
        try:
            colour = image_array(rgb, self.rgb_key, "rgb8")
            self._track(colour, image_array(depth, self.depth_key, "mono16") if depth is not None else None,
                        rgb.stamp)
        except FrameError as exc:
            self.bad_frames += 1
            self._warn(f"skipped a frame: {exc} [{self.bad_frames} skipped so far]")

    def _from_source(self) -> None:
        try:
            frame = next(self._source)           # type: ignore[arg-type]
        except StopIteration:
            self.log.info("end of %s after %d frames", self.args.source, self.frames)
            self.stop()
            return
        except SourceError as exc:
            self.log.error("%s", exc)
            self.stop()
            return
        try:
            self._track(frame.rgb, frame.depth, frame.stamp)
        except FrameError as exc:
            self.bad_frames += 1
            self._warn(f"{self.args.source} frame {frame.index}: {exc}")

    def _track(self, rgb: np.ndarray, depth: np.ndarray | None, stamp: float) -> None:
        observations = self.tracker.process(rgb, depth)
        for o in observations:
            self.pubs[o.name].put(features_message(o, stamp))
            self.seen[o.name] += o.valid
        self.frames += 1
        every = self.args.debug_every
        if every > 0 and self.frames % every == 0 and self.debug_pub.matching:
            img = self.tracker.annotate(rgb, observations)
            self.debug_pub.put(Image(width=img.shape[1], height=img.shape[0], encoding="rgb8", data=img,
                                         stamp=stamp, frame="tracker"))

    def status(self) -> dict[str, Any]:
        rejected = {} if self._source is not None else {           # samples that were not an Image at all
            "rgb": self.rgb_sub.errors, "depth": self.depth_sub.errors if self.depth_sub is not None else 0}
        return {"frames": self.frames, "bad_frames": self.bad_frames, "unpaired": self.unpaired,
                "rejected": rejected, "seen": dict(self.seen)}
