"""The camera tracker: object features on `tracker/<object>/features`."""
from __future__ import annotations

from typing import Annotated

import msgspec
import numpy as np

from shared.bus.codec import message, unit


@message("cgda.Features", 1)
class Features(msgspec.Struct, kw_only=True):
    """Named features of one tracked object at one instant; `valid` False means not seen."""
    object: str
    names: list[str]
    values: Annotated[np.ndarray, unit("per name", "in the units of `units`")]
    units: list[str] = msgspec.field(default_factory=list)
    valid: bool = True
    stamp: Annotated[float, unit("s", "the stamp of the frame the features come from")] = 0.0
