"""The action library on disk: one JSON file per generalized action, versioned.

`<library>/<name>.json` holds the interval points, the mean duration, the RBF settings and
the provenance (demonstrations used, discarded ones with their z-scores, features kept,
all parameters). Files are validated on load; a corrupt file, an unknown format version or
a wrong field raises `LibraryError` naming the file and the field. The format is
documented in this package's README.
"""
from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from .data import DataError, Feature
from .generalization import GeneralizedAction, Provenance
from ..files import write_json

__all__ = ["FORMAT", "VERSION", "LibraryError", "ActionLibrary", "to_json", "from_json"]

FORMAT = "cgda-action"
VERSION = 1
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class LibraryError(ValueError):
    """An action file that cannot be used; the message names the file and field."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Feature(_Strict):
    name: str
    unit: str = ""
    limits: tuple[float, float] | None = None


class _Scored(_Strict):
    name: str
    z: float


class _Provenance(_Strict):
    demonstrations: list[str]
    durations: list[float]
    discarded_demonstrations: list[_Scored] = []
    demonstration_scores: list[float] = []
    feature_scores: list[_Scored] = []
    discarded_features: list[_Scored] = []
    parameters: dict[str, Any] = {}


def _finite(values: list[float]) -> list[float]:
    if not all(math.isfinite(v) for v in values):
        raise ValueError("must be finite numbers")
    return values


class _Action(_Strict):
    format: Literal["cgda-action"]
    version: int
    name: str
    features: list[_Feature]
    times: list[float]
    points: list[list[float]]
    mean_duration: float
    kernel: str
    epsilon: float
    degree: int
    provenance: _Provenance

    @field_validator("times")
    @classmethod
    def _times(cls, v: list[float]) -> list[float]:
        return _finite(v)

    @field_validator("points")
    @classmethod
    def _points(cls, v: list[list[float]]) -> list[list[float]]:
        for row in v:
            _finite(row)
        return v


def to_json(model: GeneralizedAction) -> dict[str, Any]:
    """The on-disk form of `model` (a JSON-ready dict)."""
    p = model.provenance
    return {
        "format": FORMAT, "version": VERSION, "name": model.name,
        "features": [{"name": f.name, "unit": f.unit,
                      "limits": list(f.limits) if f.limits else None} for f in model.features],
        "times": model.times.tolist(), "points": model.points.tolist(),
        "mean_duration": model.mean_duration, "kernel": model.kernel,
        "epsilon": model.epsilon, "degree": model.degree,
        "provenance": {
            "demonstrations": list(p.demonstrations), "durations": list(p.durations),
            "discarded_demonstrations": [{"name": n, "z": z} for n, z in
                                         p.discarded_demonstrations],
            "demonstration_scores": list(p.demonstration_scores),
            "feature_scores": [{"name": n, "z": z} for n, z in p.feature_scores],
            "discarded_features": [{"name": n, "z": z} for n, z in p.discarded_features],
            "parameters": p.parameters,
        },
    }


def from_json(data: Any, where: str) -> GeneralizedAction:
    """A model from its on-disk form; `where` names the source in errors."""
    if not isinstance(data, dict):
        raise LibraryError(f"{where}: expected a JSON object, got {type(data).__name__}")
    if data.get("format") != FORMAT:
        raise LibraryError(f"{where}: not a CGDA action file (format is "
                           f"{data.get('format')!r}, expected {FORMAT!r})")
    if data.get("version") != VERSION:
        raise LibraryError(f"{where}: action format version {data.get('version')!r} is not "
                           f"supported; this program reads version {VERSION}")
    try:
        rec = _Action.model_validate(data)
    except ValidationError as e:
        first = e.errors()[0]
        field = ".".join(str(x) for x in first["loc"])
        raise LibraryError(f"{where}: field {field!r}: {first['msg']} "
                           f"({e.error_count()} problem(s))") from None
    p = rec.provenance
    provenance = Provenance(
        tuple(p.demonstrations), tuple(p.durations),
        tuple((s.name, s.z) for s in p.discarded_demonstrations),
        tuple(p.demonstration_scores),
        tuple((s.name, s.z) for s in p.feature_scores),
        tuple((s.name, s.z) for s in p.discarded_features), p.parameters)
    features = tuple(Feature(f.name, f.unit, f.limits) for f in rec.features)
    ragged = [i for i, row in enumerate(rec.points) if len(row) != len(features)]
    if ragged:
        raise LibraryError(f"{where}: field 'points.{ragged[0]}': {len(rec.points[ragged[0]])} "
                           f"values for {len(features)} features")
    points = np.array(rec.points, dtype=float).reshape(len(rec.points), len(features))
    try:
        return GeneralizedAction(rec.name, features, np.array(rec.times), points,
                                 rec.mean_duration, rec.kernel, rec.epsilon, rec.degree,
                                 provenance)
    except (DataError, ValueError) as e:
        raise LibraryError(f"{where}: {e}") from None


class ActionLibrary:
    """A directory of action files, one `<name>.json` per action."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)

    def path(self, name: str) -> Path:
        if not _NAME.match(name):
            raise LibraryError(f"action name {name!r} must be letters, digits, '_', '.', '-'")
        return self.directory / f"{name}.json"

    def save(self, model: GeneralizedAction) -> Path:
        """Writes atomically and durably (`shared.files`), so readers never see half a file."""
        path = self.path(model.name)
        self.directory.mkdir(parents=True, exist_ok=True)
        return write_json(path, to_json(model))

    def load_file(self, path: Path) -> GeneralizedAction:
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise LibraryError(f"{path}:{e.lineno}:{e.colno}: not valid JSON: {e.msg}") from None
        except UnicodeDecodeError as e:
            raise LibraryError(f"{path}: not a text file ({e.reason})") from None
        return from_json(data, str(path))

    def load(self, name: str) -> GeneralizedAction:
        path = self.path(name)
        if not path.is_file():
            raise LibraryError(f"{self.directory}: no action {name!r} (have {self.names()})")
        return self.load_file(path)

    def names(self) -> list[str]:
        return sorted(p.stem for p in self.directory.glob("*.json"))

    def __iter__(self) -> Iterator[GeneralizedAction]:
        return (self.load_file(p) for p in sorted(self.directory.glob("*.json")))

    def load_all(self) -> list[GeneralizedAction]:
        if not self.directory.is_dir():
            raise LibraryError(f"{self.directory}: no such action library")
        models = list(self)
        if not models:
            raise LibraryError(f"{self.directory}: the action library is empty")
        return models
