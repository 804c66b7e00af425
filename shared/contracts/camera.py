"""The RGB-D camera: the image schema on `<prefix>/xtion/rgb|depth` (and `tracker/debug`)."""
from __future__ import annotations

from typing import Annotated

import msgspec
import numpy as np

from shared.bus.codec import message, unit


@message("cgda.Image", 1)
class Image(msgspec.Struct, kw_only=True):
    """A camera frame: `rgb8` (H×W×3 uint8) or `mono16` depth in mm (H×W uint16, 0 = no return)."""
    width: Annotated[int, unit("px")]
    height: Annotated[int, unit("px")]
    encoding: str
    data: Annotated[np.ndarray, unit("", "rgb8: colour; mono16: depth in mm")]
    stamp: Annotated[float, unit("s")] = 0.0
    frame: str = ""
