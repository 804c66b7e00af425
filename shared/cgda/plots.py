"""PNG figures of the thesis's kinds, drawn off-screen (Agg canvas, no display, no pyplot).

z-score bars with the alpha line (Figs. 4.2, 7.4-7.6), per feature the time-rescaled
demonstrations with interval points and the generalized trajectory (Figs. 5.2-5.3), and a
queries x actions cost matrix (Table 7.2).
"""
from __future__ import annotations

import io
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..files import write_atomic
from .data import DemonstrationSet
from .generalization import GeneralizedAction

__all__ = ["zscores", "generalization", "cost_matrix"]


def save(fig: Figure, path: Path) -> Path:
    """A PNG written atomically (`shared.files`), so a report never holds half a figure."""
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    png = io.BytesIO()
    fig.savefig(png, dpi=100, format="png")
    return write_atomic(path, png.getvalue())


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "feature"


def zscores(labels: Sequence[str], scores: np.ndarray, threshold: float, path: Path,
            title: str) -> Path:
    """Bars of z-scores, discarded ones (above `threshold`) in red, with the threshold line."""
    fig = Figure(figsize=(max(4.0, 0.5 * len(labels) + 2), 3.5), layout="constrained")
    ax = fig.add_subplot()
    colors = ["tab:red" if s > threshold else "tab:green" for s in scores]
    ax.bar(range(len(scores)), scores, color=colors)
    ax.axhline(threshold, color="k", linestyle="--", label=f"α = {threshold:g}")
    ax.set_xticks(range(len(labels)), labels, rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("z-score")
    ax.set_title(title)
    ax.legend()
    return save(fig, path)


def generalization(demos: DemonstrationSet, model: GeneralizedAction, directory: Path
                   ) -> list[Path]:
    """One PNG per feature: demonstrations over normalized time, points, trajectory."""
    t = np.linspace(0.0, 1.0, 400)
    trajectory = model.trajectory(t)
    paths = []
    for k, feature in enumerate(model.features):
        fig = Figure(figsize=(6, 3.5), layout="constrained")
        ax = fig.add_subplot()
        for demo in demos:
            col = demo.feature_names.index(feature.name)
            ax.plot(demo.normalized_time(), demo.values[:, col], color="0.7", linewidth=0.8)
        ax.plot(t, trajectory[:, k], color="tab:blue", label="generalized")
        ax.plot(model.times, model.points[:, k], "o", color="tab:orange",
                label="interval points")
        ax.set_xlabel("normalized time")
        ax.set_ylabel(f"{feature.name} [{feature.unit}]" if feature.unit else feature.name)
        ax.set_title(f"{model.name}: {feature.name}")
        ax.legend(fontsize=8)
        paths.append(save(fig, directory / f"{_slug(model.name)}-{_slug(feature.name)}.png"))
    return paths


def cost_matrix(matrix: np.ndarray, queries: Sequence[str], actions: Sequence[str], path: Path,
                title: str) -> Path:
    """Heat map of queries x actions costs (log colour scale), the best per row in bold."""
    fig = Figure(figsize=(1.4 * len(actions) + 3, 0.6 * len(queries) + 2), layout="constrained")
    ax = fig.add_subplot()
    ax.imshow(np.log10(np.maximum(matrix, 1e-12)), cmap="viridis_r", aspect="auto")
    best = matrix.argmin(axis=1)
    for i in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            ax.text(j, i, f"{matrix[i, j]:.4g}", ha="center", va="center", color="w",
                    fontweight="bold" if j == best[i] else "normal", fontsize=8)
    ax.set_xticks(range(len(actions)), actions)
    ax.set_yticks(range(len(queries)), queries, fontsize=8)
    ax.set_title(title)
    return save(fig, path)
