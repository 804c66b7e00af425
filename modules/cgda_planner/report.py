"""Run folders: one per execution, with its request, checkpoint, JSON summary and PNG plots.

    <runs>/<action>-<strategy>-<optimizer>-s<seed>-<time>/
        request.json      what was asked (resuming needs it)
        checkpoint.json   the steps decided so far, rewritten atomically after every point
        summary.json      strategy, optimizer, seed, evaluations, wall time, errors, squares painted
        features.png      generalized vs simulated winner vs performed (Figs. 7.10–7.12)
        fitness.png       best fitness against evaluations (Fig. 7.9)
        time_per_point.png  seconds per point (Fig. 7.14)

Figures are drawn off-screen on matplotlib's Agg canvas (no display, no pyplot state).
"""
from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from shared.cgda.execution import Step


class RunFolderError(ValueError):
    """A run folder whose files cannot be used; the message names the file and field."""


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=False))
    tmp.replace(path)


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise RunFolderError(f"{path}:{e.lineno}:{e.colno}: not valid JSON: {e.msg}") from None


class RunFolder:
    """One execution's folder; it holds no state beyond the path, every call reads or writes files."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    @classmethod
    def create(cls, runs: Path, request: Mapping[str, Any]) -> RunFolder:
        name = f"{request['action']}-{request['strategy']}-{request['optimizer']}-s{request['seed']}"
        path = Path(runs) / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
        suffix = 1
        while path.exists():
            suffix += 1
            path = path.with_name(f"{path.name.rsplit('~', 1)[0]}~{suffix}")
        path.mkdir(parents=True)
        folder = cls(path)
        _write_json(path / "request.json", dict(request))
        return folder

    @staticmethod
    def unfinished(runs: Path) -> list[RunFolder]:
        """Folders with a request but no summary, oldest first: executions a restart should finish."""
        found = [RunFolder(p.parent) for p in Path(runs).glob("*/request.json")
                 if not (p.parent / "summary.json").exists()]
        return sorted(found, key=lambda f: f.path.stat().st_mtime)

    def request(self) -> dict[str, Any]:
        data = _read_json(self.path / "request.json")
        if not isinstance(data, dict):
            raise RunFolderError(f"{self.path / 'request.json'}: expected a JSON object")
        return data

    def save_steps(self, steps: Sequence[Step]) -> None:
        _write_json(self.path / "checkpoint.json", {"steps": [s.to_dict() for s in steps]})

    def load_steps(self) -> list[Step]:
        path = self.path / "checkpoint.json"
        if not path.exists():
            return []
        data = _read_json(path)
        if not isinstance(data, dict) or not isinstance(data.get("steps"), list):
            raise RunFolderError(f"{path}: field 'steps': expected a list of steps")
        steps = []
        for k, d in enumerate(data["steps"]):
            try:
                steps.append(Step.from_dict(d if isinstance(d, dict) else {}))
            except ValueError as e:
                raise RunFolderError(f"{path}: steps.{k}: {e}") from None
        return steps

    def write_summary(self, summary: Mapping[str, Any]) -> Path:
        path = self.path / "summary.json"
        _write_json(path, dict(summary))
        return path


# -- figures ----------------------------------------------------------------------------------------
def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=100)
    return path


def features_plot(path: Path, names: Sequence[str], units: Sequence[str], generalized: np.ndarray,
                  simulated: np.ndarray, performed: np.ndarray | None, camera: np.ndarray | None) -> Path:
    """Per feature: the generalized trajectory, the simulated winner and the performance (Figs. 7.10–7.12)."""
    fig = Figure(figsize=(6.5, 2.6 * len(names)), layout="constrained")
    x = np.arange(1, len(generalized) + 1)
    for k, name in enumerate(names):
        ax = fig.add_subplot(len(names), 1, k + 1)
        ax.plot(x, generalized[:, k], "-o", color="tab:blue", label="generalized")
        ax.plot(x, simulated[:, k], "s", color="tab:orange", label="simulated winner")
        if performed is not None:
            ax.plot(x, performed[:, k], "x", color="tab:green", markersize=8, label="performed (dynamic sim)")
        if camera is not None:
            ax.plot(x, camera[:, k], "+", color="tab:red", markersize=9, label="measured by the camera")
        ax.set_ylabel(f"{name} [{units[k]}]" if units[k] else name)
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7)
    ax.set_xlabel("point")
    return _save(fig, path)


def fitness_plot(path: Path, steps: Sequence[Step]) -> Path:
    """Best fitness against evaluations, each point's evolution after the previous (Fig. 7.9)."""
    fig = Figure(figsize=(6.5, 3.5), layout="constrained")
    ax = fig.add_subplot()
    offset = 0
    for s in steps:
        if len(s.history):
            ax.plot(offset + s.history[:, 0], s.history[:, 1], color="tab:blue")
        offset += s.evaluations
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best fitness")
    ax.set_title("fitness evolution")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def time_plot(path: Path, steps: Sequence[Step]) -> Path:
    """Seconds spent evolving each point (Fig. 7.14)."""
    fig = Figure(figsize=(6.5, 3.0), layout="constrained")
    ax = fig.add_subplot()
    ax.bar([s.start + 1 for s in steps], [s.seconds for s in steps], color="tab:blue")
    ax.set_xlabel("point")
    ax.set_ylabel("time [s]")
    ax.set_title("time per point")
    return _save(fig, path)
