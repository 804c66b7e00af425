"""Run folders: one per execution, with its request, checkpoint, JSON summary and PNG plots.

    <runs>/<action>-<strategy>-<optimizer>-s<seed>-<time>/
        request.json      what was asked (resuming needs it)
        checkpoint.json   the steps decided so far, rewritten atomically after every point
        summary.json      strategy, optimizer, metric, seed, evaluations, wall time, errors per point and
                          feature, squares painted, criterion, success, time per point (Fig. 7.14)
        features.png      generalized vs simulated winner vs performed (Figs. 7.10–7.12)
        fitness.png       best fitness against evaluations (Fig. 7.9)
        time_per_point.png  seconds and evaluations per point with their linear fits, beside the
                          lab's own evaluations per point for PAINT by IET (Fig. 7.14)

Figures are drawn off-screen on matplotlib's Agg canvas (no display, no pyplot state).
"""
from __future__ import annotations

import json
import os
import platform
import re
import subprocess
import time
from importlib import metadata
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from scipy.stats import linregress

from shared.cgda.execution import Step, travel
from shared.cgda.plots import save
from shared.files import write_json

LAB_PAINT_IET_CUMULATIVE_EVALUATIONS = (10, 22.4, 33.6, 44.7, 57.2, 71.2, 86.7, 102.3, 118.5, 138.5, 157, 184.8,
                                        217.2, 265.8, 334.6, 419.7, 539.2)
"""The lab's mean cumulative evaluations after each of points 0..16, PAINT by IET with ECF's steady-state
GA (roboticslab-uc3m/xgnitive `experiments/CgdaIET/PAINT/ConstrainedSST/Spatial/data-SST.txt`, quoted in
`../shared/reference/ALGORITHMS.md`): the curve our evaluations per point are drawn beside, its point k
as our k + 1 (the first evolved point)."""

LINEAR_R = 0.9
"""Pearson r from which a growth is called "about linear" (Fig. 7.14's claim): below it a straight line
explains less than 81 % of the variance."""


class RunFolderError(ValueError):
    """A run folder whose files cannot be used; the message names the file and field."""


def provenance(seed: int) -> dict[str, Any]:
    """What produced a report: the project's commit (and whether the tree had changes), the versions of
    the packages it depends on, the app file it ran in (`CGDA_APP`, set by the supervisor) and the seed."""
    root = Path(__file__).resolve().parents[2]

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    try:
        requires = metadata.requires("cgda") or []
    except metadata.PackageNotFoundError:
        requires = []
    versions = {"python": platform.python_version()}
    for req in requires:
        if "extra ==" in req:
            continue
        name = re.split(r"[\s<>=!~;\[]", req, maxsplit=1)[0]
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    status = git("status", "--porcelain")
    return {"commit": git("rev-parse", "HEAD"), "changed_files": None if status is None else bool(status),
            "packages": versions, "app": os.environ.get("CGDA_APP"), "seed": seed}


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
        write_json(path / "request.json", dict(request))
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
        write_json(self.path / "checkpoint.json", {"steps": [s.to_dict() for s in steps]})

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
        write_json(path, dict(summary))
        return path


# -- time and evaluations per point (Fig. 7.14) -------------------------------------------------------
def linear_fit(x: Sequence[float], y: Sequence[float]) -> dict[str, float | None]:
    """Least-squares line y ≈ slope·x + intercept and Pearson's r (None when y does not vary)."""
    if len(x) < 2 or len(set(x)) < 2:
        raise ValueError(f"a linear fit needs at least 2 distinct x values, got {list(x)}")
    fit = linregress(np.asarray(x, float), np.asarray(y, float))
    r = float(fit.rvalue)
    return {"slope": float(fit.slope), "intercept": float(fit.intercept), "r": r if np.isfinite(r) else None}


def verdict(fit: Mapping[str, float | None], unit: str) -> str:
    """One line saying whether the fitted quantity grows about linearly with the point."""
    r = fit["r"]
    if r is None:
        return "does not grow linearly: r undefined (the same value at every point)"
    grows = r >= LINEAR_R and fit["slope"] > 0
    return (f"{'grows about linearly' if grows else 'does not grow linearly'}: r = {r:.2f}, "
            f"slope {fit['slope']:.3g} {unit} per point")


def point_growth(steps: Sequence[Step], lab: Sequence[float] | None = None) -> dict[str, Any] | None:
    """Seconds and evaluations per point, cumulative evaluations, their linear fits and verdicts;
    `lab` (cumulative evaluations per point) is fitted the same way, beside ours. None unless every
    step decided one point (individual, IET) and there are at least 3: full evolution has no time
    per point."""
    if len(steps) < 3 or any(len(s.joints) != 1 for s in steps):
        return None
    points = [s.start + 1 for s in steps]
    seconds = [s.seconds for s in steps]
    evaluations = [s.evaluations for s in steps]
    out: dict[str, Any] = {
        "points": points, "seconds": seconds, "evaluations": evaluations,
        "cumulative_evaluations": np.cumsum(evaluations).tolist(),
        "seconds_fit": linear_fit(points, seconds), "evaluations_fit": linear_fit(points, evaluations)}
    out["verdict"] = verdict(out["seconds_fit"], "s")               # Fig. 7.14's claim is about time
    out["evaluations_verdict"] = verdict(out["evaluations_fit"], "evaluations")
    if lab is not None:
        per_point = np.diff(lab, prepend=0.0).tolist()
        out["lab_cumulative_evaluations"] = list(lab)
        out["lab_evaluations"] = per_point
        out["lab_evaluations_fit"] = fit = linear_fit(range(1, len(lab) + 1), per_point)
        out["lab_evaluations_verdict"] = verdict(fit, "evaluations")
    return out


# -- figures ----------------------------------------------------------------------------------------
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
    return save(fig, path)


def joints_plot(path: Path, joints: Sequence[int], start: np.ndarray, simulated: np.ndarray,
                performed: np.ndarray | None) -> Path:
    """The evolved joints point by point from the start pose, titled with the path's travel (the sum of
    the largest joint move per point, which sets the time at the velocity limit)."""
    fig = Figure(figsize=(6.5, 3.5), layout="constrained")
    ax = fig.add_subplot()
    x = np.arange(len(simulated) + 1)
    path_ = np.vstack([start[None], simulated])
    for k, j in enumerate(joints):
        line, = ax.plot(x, path_[:, k], "-o", markersize=3, label=f"joint {j}")
        if performed is not None:
            ax.plot(x[1:], performed[:, k], "x", color=line.get_color(), markersize=6)
    title = f"joint path: travel {travel(start, simulated):.0f} deg (simulated winner)"
    if performed is not None:
        title += f", {travel(start, performed):.0f} deg performed (x)"
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("point (0: start pose)")
    ax.set_ylabel("joint [deg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save(fig, path)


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
    return save(fig, path)


def time_plot(path: Path, steps: Sequence[Step], growth: Mapping[str, Any] | None) -> Path:
    """Seconds spent evolving each point (Fig. 7.14); with `point_growth`'s figures, the seconds and
    the evaluations per point with their fitted lines and verdicts, and the cumulative evaluations,
    each beside the lab's when it has them."""
    if growth is None:
        fig = Figure(figsize=(6.5, 3.0), layout="constrained")
        ax = fig.add_subplot()
        ax.bar([s.start + 1 for s in steps], [s.seconds for s in steps], color="tab:blue")
        ax.set_xlabel("point")
        ax.set_ylabel("time [s]")
        ax.set_title("time per evolution (no time per point: one evolution decides several)", fontsize=9)
        return save(fig, path)
    fig = Figure(figsize=(6.5, 9.0), layout="constrained")
    x = np.asarray(growth["points"], float)
    lab = growth.get("lab_cumulative_evaluations")
    lab_x = np.arange(1, len(lab) + 1) if lab is not None else None
    lab_label = "lab (xgnitive SST, PAINT by IET)"
    panels = (("seconds", "time [s]", f"time per point {growth['verdict']}"),
              ("evaluations", "evaluations", f"evaluations per point {growth['evaluations_verdict']}"
               + (f"\nthe lab's {growth['lab_evaluations_verdict']}" if lab is not None else "")))
    for k, (key, label, said) in enumerate(panels):
        ax = fig.add_subplot(3, 1, k + 1)
        fit = growth[f"{key}_fit"]
        ax.bar(x, growth[key], color="tab:blue", label="ours")
        ax.plot(x, fit["slope"] * x + fit["intercept"], "--", color="tab:orange", label="least-squares line")
        if key == "evaluations" and lab is not None:
            ax.plot(lab_x, growth["lab_evaluations"], "-o", color="tab:green", markersize=3, label=lab_label)
        ax.set_ylabel(label)
        ax.set_title(said, fontsize=9)
        ax.legend(fontsize=7)
    ax = fig.add_subplot(3, 1, 3)
    ax.plot(x, growth["cumulative_evaluations"], "-o", color="tab:blue", markersize=3, label="ours")
    if lab is not None:
        ax.plot(lab_x, lab, "-o", color="tab:green", markersize=3, label=lab_label)
    ax.set_ylabel("cumulative evaluations")
    ax.set_xlabel("point")
    ax.legend(fontsize=7)
    return save(fig, path)
