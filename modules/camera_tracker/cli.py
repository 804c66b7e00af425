"""`cgda track VIDEO|FOLDER --config CFG`: the camera tracker offline, features per frame.

The same `Tracker` as the module, on a video file or an image folder (with an optional folder of
16-bit depth PNGs). Bad input ends with `error: <what>` on stderr and exit status 2.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any, Optional

import typer


def _frame_json(index: int, stamp: float, observations) -> dict[str, Any]:
    return {"index": index, "stamp": stamp,
            "objects": {o.name: {"valid": o.valid,
                                 "features": {n: (v if o.valid else None) for n, v in o.as_dict().items()}}
                        for o in observations}}


def _frame_text(index: int, stamp: float, observations) -> str:
    parts = [f"{o.name}: " + (" ".join(f"{n}={v:.6g}" for n, v in o.as_dict().items()) if o.valid else "not seen")
             for o in observations]
    return f"frame {index} t={stamp:.3f} | " + " | ".join(parts)


def track(
    source: Annotated[Path, typer.Argument(help="video file or folder of images", show_default=False)],
    config: Annotated[Path, typer.Option("--config", help="tracker config file (YAML)", show_default=False)],
    depth: Annotated[Optional[Path], typer.Option(help="folder of 16-bit depth PNGs (mm), one per image")] = None,
    fps: Annotated[float, typer.Option(min=0.001, help="frame rate of an image folder")] = 30.0,
    json_: Annotated[bool, typer.Option("--json", help="print JSON: {frames: [{index, stamp, objects}]}")] = False,
    output: Annotated[Optional[Path], typer.Option(help="write to this file instead of stdout")] = None,
) -> None:
    """Run the camera tracker on a video or image folder and print the features of every frame."""
    from .config import ConfigError, load_config
    from .sources import SourceError, open_frames
    from .tracker import FrameError, Tracker

    try:
        tracker = Tracker(load_config(config))
        frames = open_frames(source, depth, fps)
        out = output.open("w") if output else sys.stdout
        try:
            collected = []
            for frame in frames:
                try:
                    obs = tracker.process(frame.rgb, frame.depth)
                except FrameError as exc:
                    raise FrameError(f"{source} frame {frame.index}: {exc}") from None
                if json_:
                    collected.append(_frame_json(frame.index, frame.stamp, obs))
                else:
                    print(_frame_text(frame.index, frame.stamp, obs), file=out)
            if json_:
                json.dump({"source": str(source), "frames": collected}, out)
                out.write("\n")
        finally:
            if output:
                out.close()
    except (ConfigError, SourceError, FrameError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
